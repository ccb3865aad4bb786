# A 2-layer, 32-wide Transformer for smoke runs and tests (seconds on a CPU).
defaults:
  - transformer
  - _self_
policy:
  d_model: 32
  n_layers: 2
  n_heads: 2
  d_ff: 64
  feature_hidden: 64
