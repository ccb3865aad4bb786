# @package _global_
# The paper's settings: frozen DINOv2 ViT-B/14-reg (pretrained weights from the local HF cache),
# L=12/H=8/d=384 decoder, T=8, batch 16, 20 epochs, AdamW 1e-4 / wd 0.01, top-k sampling k=2.
defaults:
  - override /goal: image
  - override /data: paper
  - override /encoder: dinov2_vitb14_reg
  - override /model: transformer
experiment_name: paper
torch_threads: null   # all cores (the paper-size model is big enough to use them)
datamodule:
  context_length: 8
  batch_size: 16
model:
  policy: {d_model: 384, n_layers: 12, n_heads: 8, d_ff: 1024}
  optimizer: {lr: 1.0e-4, weight_decay: 0.01}
trainer:
  max_epochs: 20
eval:
  sampling: {k: 2, temperature: 1.0}
