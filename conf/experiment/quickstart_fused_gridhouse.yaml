# @package _global_
# The quickstart with the shipped GridHouse-pretrained goal-fused CNN (frozen, cached features)
# instead of the random `tiny` encoder: `python -m ignav.train +experiment=quickstart_fused_gridhouse`.
defaults:
  - override /data: quickstart
  - override /encoder: fused_cnn_gridhouse
  - override /model: transformer_small
experiment_name: quickstart_fused_gridhouse
