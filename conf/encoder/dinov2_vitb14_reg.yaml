# The paper's encoder: frozen DINOv2 ViT-B/14 with registers (facebook/dinov2-with-registers-base).
# Default recipe: CLS of the last 4 blocks + mean patch token = 3840 dims.
_target_: ignav.models.encoder.FrozenEncoder
name: dinov2_vitb14_reg
pretrained: true
# A local directory holding config.json + model.safetensors, or a Hugging Face id that is looked up
# in the local HF cache only (never downloaded at run time).
weights: facebook/dinov2-with-registers-base
hf_config:
  hidden_size: 768
  num_hidden_layers: 12
  num_attention_heads: 12
  mlp_ratio: 4
  patch_size: 14
  image_size: 518
  num_register_tokens: 4
  layerscale_value: 1.0
  layer_norm_eps: 1.0e-6
recipe:
  blocks: 4      # last N blocks whose CLS token is used
  cls: true
  pool: mean     # last-block patch tokens: mean | grid2 | grid3 | none
image_size: 126  # 128x128 observations are resized (bilinear, antialiased) to 9x9 patches of 14
dtype: auto      # bf16 | fp32 | auto (bf16 on CUDA or AMX CPUs, where it is faster; else fp32)
seed: 0          # only used when pretrained=false (seeded random weights)
# End to end: trainable=true trains the encoder with the policy from images (needs
# datamodule.source=images; fp32); checkpoints then hold its weights.
trainable: false
augment:         # training batches only (ignav.models.augment); 0 = off
  shift: 0         # random shift of up to +-shift pixels (replicate-pad + random crop)
  brightness: 0.0  # colour-jitter factors drawn from [1 - x, 1 + x]
  contrast: 0.0
  saturation: 0.0
  seed: 0          # of the per-step draws (with the global step)
