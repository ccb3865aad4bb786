# @package _global_
# Where the policy's goal input comes from: privileged training, camera-only test (the default).
# The policy trains with the goal's pose while the goal is in view (model.inputs=[goal_pose_in_view],
# the simulator's, in training only); every rollout takes that input from the goal tracker fed by the
# geometric localiser's fixes and the agent's own moves (eval.goal_source=tracker), and stops by the
# tracker (eval.stop=tracking). Camera only at test, and every table says so.
# Findings: experiments/tracking/. The goal image only (the paper's loop): goal=image.
model:
  inputs: [goal_pose_in_view]
eval:
  goal_source: tracker
  stop: tracking
