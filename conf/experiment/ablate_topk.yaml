# @package _global_
# Top-k sampling ablation (k = 1..4) for online evaluation: `python -m ignav.train -m +experiment=ablate_topk`.
defaults:
  - override /model: transformer
experiment_name: ablate_topk
hydra:
  sweeper:
    params:
      eval.sampling.k: 1,2,3,4
