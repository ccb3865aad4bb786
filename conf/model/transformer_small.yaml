# A small GCBC Transformer for the quickstart: same architecture as `transformer` (the paper's),
# 4 blocks of width 128, so 20 epochs on the quickstart dataset take a few minutes on 2 CPU cores.
defaults:
  - transformer
  - _self_
policy:
  d_model: 128
  n_layers: 4
  n_heads: 4
  d_ff: 512
  feature_hidden: 256
optimizer:
  lr: 5.0e-4
