# @package _global_
# DAgger on the study dataset (conf/data/study.yaml, the oracle's store): transformer_small as in
# experiments/, 3 rounds of 2 fresh episodes per category in each of the 48 train scenes (576 per
# round), β = 0.5, 0.25, 0.125, fine-tuning 4 epochs per round. On a small CPU shrink the rounds,
# e.g. dagger.num_scenes=16 (192 episodes per round).
defaults:
  - override /data: study
  - override /encoder: tiny
  - override /model: transformer_small
  - override /logger: csv
experiment_name: dagger_study
datamodule:
  batch_size: 32
trainer:
  enable_progress_bar: false
dagger:
  rounds: 3
  episodes_per_category: 2
  num_shards: 4
  workers: 2
  epochs_per_round: 4
  test_rounds: last
