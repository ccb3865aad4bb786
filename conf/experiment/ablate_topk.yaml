# @package _global_
# Top-k sampling ablation (k = 1, 2, 3, 4) in online evaluation on the test episodes:
#   python -m ignav.train +experiment=ablate_topk       # train once, then a row per k: <run>/eval_sweep/
#   python -m ignav.evaluate -m +experiment=ablate_topk ckpt_path=<run dir>   # a trained run: a job per k
# It sweeps only eval.*, so `ignav.train -m` refuses it (each job would train the same model).
experiment_name: ablate_topk
hydra:
  sweeper:
    params:
      eval.sampling.k: 1,2,3,4
