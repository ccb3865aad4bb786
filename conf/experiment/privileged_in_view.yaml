# @package _global_
# The in-view bound: the goal's position and heading in the policy's own frame, as +experiment=privileged
# gives them, but only at steps where the goal is in view (inside the field of view, no wall on the
# sight line: ignav.sim.visibility.in_view), zeros and an in-view bit of 0 elsewhere
# (ignav.sim.step_inputs.goal_pose_in_view). It bounds what an encoder that locates a visible goal
# perfectly would buy; out of view the policy has its camera only. On the study data:
#   python -m ignav.train +experiment=privileged_in_view data=study datamodule.batch_size=32
defaults:
  - override /goal: image
model:
  inputs: [goal_pose_in_view]
experiment_name: privileged_in_view
