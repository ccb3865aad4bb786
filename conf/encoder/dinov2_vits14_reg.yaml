# Frozen DINOv2 ViT-S/14 with registers (facebook/dinov2-with-registers-small); 5 x 384 = 1920 dims.
defaults:
  - dinov2_vitb14_reg
  - _self_
name: dinov2_vits14_reg
weights: facebook/dinov2-with-registers-small
hf_config:
  hidden_size: 384
  num_attention_heads: 6
