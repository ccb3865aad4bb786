# @package _global_
# The goal-fused CNN frozen (seeded random weights) with cached features: `ignav.features` caches
# each frame encoded with its episode's goal (key `fused_cnn...fused-episode-goal...`), then the
# policy trains on them like on any cached features.
defaults:
  - override /goal: image
  - override /encoder: fused_cnn
experiment_name: features_fused_cnn
