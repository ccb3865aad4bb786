# `python -m ignav.train`: fit + test. With no arguments it runs the quickstart setting, building the
# quickstart stores and features first when they are missing (data.build).
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - encoder: tiny
  - model: transformer
  - callbacks: default
  - logger: wandb
  - trainer: default
  - eval: default
  - hydra: default
  - experiment: null
  - optional local: default

task_name: train
experiment_name: quickstart   # W&B group; each experiment sets its own
seed: 0
train: true
test: true
# Resume: ckpt_path=<run>/checkpoints/last.ckpt continues that run (its config, run dir, W&B id).
ckpt_path: null
