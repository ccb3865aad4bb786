# BC-GRU baseline: the same features, previous-action embedding and training loop as the Transformer.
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
# true: at rollout the GRU steps once per action and keeps its hidden state for the whole episode
# (training still runs on T-step windows from a zero state; train with a long T, e.g.
# datamodule.context_length=64, so windows cover whole episodes: +experiment=gru_episode).
episode_state: false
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
