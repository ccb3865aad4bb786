# @package _global_
# The no-argument setting of `python -m ignav.train`, spelled out: the quickstart dataset, the tiny
# seeded encoder (no downloads), a small 4-layer decoder (conf/model/transformer_small.yaml).
defaults:
  - override /data: quickstart
  - override /encoder: tiny
  - override /model: transformer_small
experiment_name: quickstart
