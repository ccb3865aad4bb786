# @package _global_
# Where the policy's goal input comes from, for apps that train no policy (collect, features,
# evaluate: a checkpoint brings its own inputs, and evaluate follows its goal source and stop):
# nothing to set. It is there so that an experiment's `override /goal: ...` composes in every app.
