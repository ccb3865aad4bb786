# @package _global_
# The goal-fused CNN (conf/encoder/fused_cnn.yaml) trained end to end with the policy from 64x64
# views: `python -m ignav.train +experiment=e2e_fused_cnn [data=study ...]`. Batches carry images
# (held in memory at the encoder's size), not cached features; checkpoints hold the encoder.
defaults:
  - override /goal: image
  - override /encoder: fused_cnn
experiment_name: e2e_fused_cnn
encoder:
  trainable: true
  image_size: 64
datamodule:
  source: images
  image_size: ${encoder.image_size}
model:
  optimizer:
    fused: true   # AdamW's fused kernel: several times faster per step than the default on CPU
