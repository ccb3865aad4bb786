# @package _global_
# Seconds: DAgger on the smoke dataset with a tiny decoder, one round of one episode per category.
defaults:
  - override /data: smoke
  - override /encoder: tiny
  - override /model: transformer_tiny
  - override /logger: csv
experiment_name: dagger_smoke
datamodule:
  batch_size: 4
trainer:
  max_epochs: 1
  num_sanity_val_steps: 0
  log_every_n_steps: 1
  enable_progress_bar: false
dagger:
  rounds: 1
  num_shards: 2
  epochs_per_round: 1
  batch_size: 4
