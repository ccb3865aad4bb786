# @package _global_
# Bump sensor: the policy also gets the collided bit of its previous step (a blocked move leaves the
# view unchanged, so without it a collision is invisible). ignav.sim.step_inputs computes it from the
# store's `collided` column in training and from the env's last step at rollout.
defaults:
  - override /goal: image
model:
  inputs: [collided]
experiment_name: bump_sensor
