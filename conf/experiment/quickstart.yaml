# @package _global_
# The no-argument setting of `python -m ignav.train`, spelled out: the quickstart dataset, the shipped
# GridHouse-pretrained goal-fused CNN (frozen, cached features; conf/encoder/fused_cnn_gridhouse.yaml),
# a small 4-layer decoder (conf/model/transformer_small.yaml), trained with the goal's pose while in
# view and tested on the goal tracker (conf/goal/tracker.yaml: camera only at test). The paper's late
# fusion with a random per-image encoder is `+experiment=quickstart_tiny`; the paper's own setting is
# `+experiment=paper`.
defaults:
  - override /goal: tracker
  - override /data: quickstart
  - override /encoder: fused_cnn_gridhouse
  - override /model: transformer_small
experiment_name: quickstart
