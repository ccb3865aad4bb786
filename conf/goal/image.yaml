# @package _global_
# Where the policy's goal input comes from: the goal image only (the paper's loop). No per-step goal
# input; the policy's own STOP (eval.stop=sample). Experiments about the image path (encoders,
# end to end, the paper's setting, the ladder's camera rows) and those that set model.inputs
# themselves name it. The default is goal=tracker (conf/goal/tracker.yaml).
model:
  inputs: []
eval:
  goal_source: null
  stop: sample
