# @package _global_
# Context length ablation: `python -m ignav.train -m +experiment=ablate_context` (T in 2, 4, 8, 16).
defaults:
  - override /model: transformer
experiment_name: ablate_context
hydra:
  sweeper:
    params:
      data.context_length: 2,4,8,16
