# A seconds-sized dataset for tests (`+experiment=smoke` pairs it with small batches).
defaults:
  - quickstart
  - _self_
name: smoke
scenes:
  train: {seed_start: 0, count: 2}
  val: {seed_start: 100000, count: 1}
  test: {seed_start: 200000, count: 1}
episodes_per_category:
  train: 1
  val: 1
  test: 1
