# @package _global_
# Context length ablation: `python -m ignav.train -m +experiment=ablate_context` (T in 2, 4, 8, 16).
# It keeps the model of the base config (the quickstart's transformer_small); add `model=transformer`
# for the paper-size decoder (hours per job on a CPU).
experiment_name: ablate_context
hydra:
  sweeper:
    params:
      datamodule.context_length: 2,4,8,16
