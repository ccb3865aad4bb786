# @package _global_
# Top-k sampling ablation (k = 1, 2, 3, 4) in online evaluation of one trained checkpoint:
#   python -m ignav.train                                                    # train once
#   python -m ignav.evaluate -m +experiment=ablate_topk ckpt_path=<run dir>   # a row per k + sweep.md
# It changes no model or data group, so it composes with both apps; with `ignav.train -m` the k only
# reaches the periodic online evaluation (callbacks=online_eval).
experiment_name: ablate_topk
hydra:
  sweeper:
    params:
      eval.sampling.k: 1,2,3,4
