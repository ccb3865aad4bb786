# The quickstart dataset: small enough that collect + features + train + test fit in minutes on 2 cores.
# The dataset spec, read by ignav.collect (what to build), ignav.features and ignav.train (where it
# is). Scene seed ranges per split are disjoint (unseen test scenes). The windows that train reads
# from it are the datamodule group's job (conf/datamodule/).
defaults:
  - schema               # the settings' types, ranges, meanings and shared defaults: ignav/schema/data.py
  - _self_
name: quickstart
scenes:
  train: {seed_start: 0, count: 48}
  val: {seed_start: 100000, count: 2}
  test: {seed_start: 200000, count: 8}
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 4
  val: 1
  test: 2
