# @package _global_
# Camera only in training and test: each step the policy reads a goal tracker's goal
# (model.inputs=[goal_tracked]: ignav.localize.tracker fed by model.localizer's fixes of (goal
# image, view) and the agent's own moves, replayed along the stored episodes in training), and
# STOPs where the tracker holds the goal within reach (eval.stop=tracking). Training first caches
# the localiser's answer for every frame (<data.dir>/goal_estimates/). Findings: experiments/tracking/.
defaults:
  - override /goal: image
model:
  inputs: [goal_tracked]
eval:
  stop: tracking
experiment_name: camera_tracked
