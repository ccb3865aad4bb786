# A paper-scale GridHouse dataset (for a GPU machine; tens of GB of frames): many training scenes,
# unseen test scenes with 1000 episodes per (path type, difficulty) as in the original test sets.
defaults:
  - quickstart
  - _self_
name: paper
scenes:
  train: {seed_start: 0, count: 400}
  val: {seed_start: 100000, count: 20}
  test: {seed_start: 200000, count: 100}
episodes_per_category:
  train: 5
  val: 2
  test: 10
