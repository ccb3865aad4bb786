# @package _global_
# The BC-GRU baseline on the same features and windows.
defaults:
  - override /model: gru
experiment_name: baseline_gru
