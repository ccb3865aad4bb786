# GCBC Transformer, the paper's defaults (L=12, H=8, d=384, FFN=1024). Built by ignav.train as a
# GCBCModule, which itself builds the frozen encoder and the policy from these plain configs.
_target_: ignav.models.module.GCBCModule
_recursive_: false
encoder: ${encoder}
context_length: ${datamodule.context_length}
policy:
  _target_: ignav.models.policy.GCBCTransformer
  d_model: 384
  n_layers: 12
  n_heads: 8
  d_ff: 1024
  dropout: 0.1
  # Not given by the paper; 2048 puts the ViT-B model at 25.4M parameters, near the reported 27M
  # (see ignav/models/policy.py).
  feature_hidden: 2048
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 1.0e-4
  weight_decay: 0.01
scheduler:
  # Epoch-wise decay: lr_e = lr * gamma^e.
  _target_: torch.optim.lr_scheduler.ExponentialLR
  _partial_: true
  gamma: 0.95
