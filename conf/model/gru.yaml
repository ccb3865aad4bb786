# BC-GRU baseline: the same features, previous-action embedding and training loop as the Transformer.
_target_: ignav.models.module.GCBCModule
_recursive_: false
encoder: ${encoder}
context_length: ${datamodule.context_length}
# > 0: a goal-distance head (log1p geodesic metres) trained jointly with this loss weight; 0: none (the paper)
distance_weight: 0.0
policy:
  _target_: ignav.models.gru.BCGRU
  d_model: 384
  n_layers: 2
  dropout: 0.1
  feature_hidden: 2048
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 1.0e-4
  weight_decay: 0.01
scheduler:
  _target_: torch.optim.lr_scheduler.ExponentialLR
  _partial_: true
  gamma: 0.95
