# @package _global_
# The per-image `tiny` encoder (late fusion, the paper's layout) trained end to end with the policy
# from 56x56 views (4x4 patches of 14): the late-fusion counterpart of `e2e_fused_cnn`.
defaults:
  - override /goal: image
  - override /encoder: tiny
experiment_name: e2e_tiny
encoder:
  trainable: true
  image_size: 56
  dtype: fp32
datamodule:
  source: images
  image_size: ${encoder.image_size}
