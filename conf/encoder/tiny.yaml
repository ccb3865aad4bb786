# A 2-layer, 32-wide DINOv2-with-registers with seeded random weights: same code path, for tests.
defaults:
  - dinov2_vitb14_reg
  - _self_
name: tiny
pretrained: false
weights: null
hf_config:
  hidden_size: 32
  num_hidden_layers: 2
  num_attention_heads: 2
recipe:
  blocks: 2
  pool: grid2
