# A seconds-sized dataset for tests.
defaults:
  - quickstart
  - _self_
name: smoke
scenes:
  train: {seed_start: 0, count: 2}
  val: {seed_start: 100000, count: 1}
  test: {seed_start: 200000, count: 1}
episodes_per_category:
  train: 1
  val: 1
  test: 1
# DataModule: small batches so even 12 train trajectories give a few steps per epoch.
batch_size: 4
