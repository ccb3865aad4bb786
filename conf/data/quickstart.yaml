# The quickstart dataset: small enough that collect + features + train + test fit in ~15 min on 2 cores.
# Dataset spec (read by ignav.collect): scene seed ranges per split are disjoint (unseen test scenes).
name: quickstart
dir: ${paths.data_dir}/${data.name}
image_size: 128
seed: 0
scenes:
  train: {seed_start: 0, count: 16}
  val: {seed_start: 100000, count: 2}
  test: {seed_start: 200000, count: 4}
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 3
  val: 1
  test: 2
expert:
  noise: 0.0             # probability of a random action per step (the expert then recovers)
# DataModule keys (read by ignav.data.datamodule) are added by the training room.
