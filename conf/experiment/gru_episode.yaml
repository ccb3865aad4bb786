# @package _global_
# BC-GRU with episode-long memory: trained on 64-step windows (most expert episodes fit whole, and a
# window shorter than its episode starts at a random step from a zero state, as before); at rollout
# the GRU steps once per action and carries its hidden state over the whole episode.
defaults:
  - override /model: gru
model:
  episode_state: true
datamodule:
  context_length: 64
experiment_name: gru_episode
