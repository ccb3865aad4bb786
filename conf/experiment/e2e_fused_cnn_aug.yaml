# @package _global_
# `e2e_fused_cnn` with augmentation of the training batches: random shifts of up to 4 pixels and
# colour jitter (ignav.models.augment), drawn per image from (encoder.augment.seed, global step).
defaults:
  - e2e_fused_cnn
experiment_name: e2e_fused_cnn_aug
encoder:
  augment:
    shift: 4
    brightness: 0.2
    contrast: 0.2
    saturation: 0.2
    seed: ${seed}
