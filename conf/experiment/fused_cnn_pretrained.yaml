# @package _global_
# The goal-fused CNN, GridHouse-pretrained (`python -m ignav.pretrain +experiment=pretrain_fused_cnn`)
# and frozen: `ignav.features` caches each frame encoded with its episode's goal, then the policy
# trains on the cached features. Point encoder.weights elsewhere for another pretraining.
defaults:
  - override /encoder: fused_cnn
experiment_name: fused_cnn_pretrained
encoder:
  pretrained: true
  weights: ${paths.log_dir}/pretrain/fused_cnn_gridhouse
