# @package _global_
# The quickstart as it was before the ladder study (experiments/ladder): the paper's layout (a
# per-image encoder fused late with the goal token) with the seeded random `tiny` encoder.
# `python -m ignav.train +experiment=quickstart_tiny`.
defaults:
  - override /goal: image
  - override /data: quickstart
  - override /encoder: tiny
  - override /model: transformer_small
experiment_name: quickstart_tiny
