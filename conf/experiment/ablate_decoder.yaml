# @package _global_
# Decoder size ablation: depth x width (heads fixed at 8), `-m +experiment=ablate_decoder`.
defaults:
  - override /model: transformer
experiment_name: ablate_decoder
hydra:
  sweeper:
    params:
      model.policy.n_layers: 3,6,12
      model.policy.d_model: 192,384
