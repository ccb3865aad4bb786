# @package _global_
# The no-argument setting of `python -m ignav.train`, spelled out: the quickstart dataset, the tiny
# seeded encoder (no downloads), a 4-layer decoder, ~a minute of training on 2 CPU cores.
defaults:
  - override /data: quickstart
  - override /encoder: tiny
  - override /model: transformer
experiment_name: quickstart
