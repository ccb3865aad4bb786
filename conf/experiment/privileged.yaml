# @package _global_
# Privileged upper bound: the policy also gets the goal's position and heading in its own frame
# (PointNav-style GPS + compass, ignav.sim.step_inputs.goal_pose) at every step, in training and at
# rollout. Same data, training and rollout as the plain policy; it should succeed almost always
# online, else the training or rollout loop has a defect. On the study data:
#   python -m ignav.train +experiment=privileged data=study datamodule.batch_size=32
defaults:
  - override /goal: image
model:
  inputs: [goal_pose]
experiment_name: privileged
