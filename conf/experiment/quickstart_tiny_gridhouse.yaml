# @package _global_
# The quickstart with the shipped GridHouse-pretrained tiny encoder instead of the random one:
# `python -m ignav.train +experiment=quickstart_tiny_gridhouse`.
defaults:
  - override /goal: image
  - override /data: quickstart
  - override /encoder: tiny_gridhouse
  - override /model: transformer_small
experiment_name: quickstart_tiny_gridhouse
