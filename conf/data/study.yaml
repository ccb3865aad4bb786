# The experiments/ study: the quickstart recipe scaled up so that collect + features +
# train (Transformer, BC-GRU, context sweep, seeds) + online evaluation fit a CPU budget
# (experiments/study1/README.md trains on it with datamodule.batch_size=32).
# Not `defaults: [quickstart]`, so that later quickstart changes cannot alter it; the expert and
# the image size are the schema's shared defaults (ignav/schema/data.py).
# Dataset spec (read by ignav.collect, ignav.features and ignav.train): scene seed ranges per split
# are disjoint (unseen test scenes).
defaults:
  - schema               # the settings' types, ranges, meanings and shared defaults: ignav/schema/data.py
  - _self_
name: study
scenes:
  train: {seed_start: 0, count: 48}
  val: {seed_start: 100000, count: 4}
  test: {seed_start: 200000, count: 10}   # unseen scenes
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 10              # 48 x 6 x 10 = 2880 train episodes
  val: 2                 # 48 val episodes
  test: 4                # 240 test episodes, 40 per (path type, difficulty)
