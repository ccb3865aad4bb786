# GCBC Transformer, the paper's defaults (L=12, H=8, d=384, FFN=1024). Built by ignav.train as a
# GCBCModule, which itself builds the frozen encoder and the policy from these plain configs.
#
# Parameter count (paper: "27M excluding the encoder"). With ViT-B/14 features (3840 = 4 CLS + mean
# patch, x768) and the decoder as stated (L=12, H=8, d=384, FFN=1024) the decoder is 16.6M; the rest
# is almost all the feature MLP, whose hidden width the paper does not give. A hidden width of d (the
# plain reading) totals 18.2M; `feature_hidden: 2048` (below) totals 25.4M, within 10% of the
# paper's figure (tests/models/test_policy.py checks this). The other reading that lands on it: a
# decoder with PyTorch's default FFN width 2048 (nn.TransformerEncoderLayer) and a d-wide feature MLP
# totals 27.8M, so the paper's "FFN 1024" and "27M" may not describe the same model; we keep the
# stated FFN and widen the feature MLP.
_target_: ignav.models.module.GCBCModule
_recursive_: false
encoder: ${encoder}
context_length: ${datamodule.context_length}
# Per-step extra policy inputs (ignav.task.STEP_INPUTS, computed by ignav.sim.step_inputs), added to
# each observation token: [] (the paper's model) | [goal_pose] (privileged GPS + compass, an upper
# bound) | [goal_pose_in_view] (the same only while the goal is in view: what a perfect goal-locating
# encoder could give) | [goal_bearing_in_view] (of that, the bearing and the bit only) |
# [goal_in_view] (the in-view bit alone) | [goal_overlap] (the goal image's content is in view) |
# [collided] (bump sensor: the previous move was blocked) | [goal_pose, collided] |
# [goal_estimate] (camera only: what model.localizer says of the goal image and the view, each step).
inputs: []
localizer: geometric  # the goal localiser behind goal_estimate (conf/localizer/: geometric | learned)
episode_state: false  # recurrent policies only (model=gru); a Transformer decodes T-step windows
# > 0: a goal-distance head (log1p geodesic metres) trained jointly with this loss weight; 0: none (the paper)
distance_weight: 0.0
policy:
  _target_: ignav.models.policy.GCBCTransformer
  d_model: 384
  n_layers: 12
  n_heads: 8
  d_ff: 1024
  dropout: 0.1
  # Not given by the paper; 2048 puts the ViT-B model at 25.4M parameters, near the reported 27M
  # (see the comment at the top of this file).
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
