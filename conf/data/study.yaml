# The experiments/ study (issue 6): the quickstart recipe scaled up so that collect + features +
# train (Transformer, BC-GRU, context sweep) + online evaluation fit about 1-2 h on a 2-core CPU.
# Test scenes are unseen (disjoint seed range); ~40 test episodes per (path type, difficulty).
defaults:
  - quickstart
  - _self_
name: study
scenes:
  train: {seed_start: 0, count: 48}
  val: {seed_start: 100000, count: 4}
  test: {seed_start: 200000, count: 10}
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 10              # 48 x 6 x 10 = 2880 train episodes
  val: 2                 # 48 val episodes
  test: 4                # 240 test episodes, 40 per category
batch_size: 32
