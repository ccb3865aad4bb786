# @package _global_
# Seconds: the smoke dataset, the tiny encoder, a 2-layer 32-wide decoder, 2 short epochs.
defaults:
  - override /goal: image
  - override /data: smoke
  - override /encoder: tiny
  - override /model: transformer_tiny
  - override /logger: csv
experiment_name: smoke
datamodule:
  batch_size: 4   # small batches so even 12 train trajectories give a few steps per epoch
model:
  optimizer:
    lr: 1.0e-3
trainer:
  max_epochs: 2
  num_sanity_val_steps: 1
  log_every_n_steps: 1
