# python -m ignav.collect: expert trajectories of one scene split into ${data.dir}/<split>.zarr.
# Shards for a cluster: `python -m ignav.collect -m split=train shard=0,1,2,3 num_shards=4`
# writes <out>/shard-0000i-of-00004.zarr, which the store reader opens as one dataset.
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - goal: none     # no policy to train here (conf/goal/none.yaml)
  - hydra: default

task_name: collect
split: train          # train | val | test (scene seed ranges in data.scenes)
shard: 0
num_shards: 1
workers: auto         # worker processes (auto = one per CPU core); results do not depend on it
out: ${data.dir}/${split}.zarr
progress: true
verbose: false        # true: print the summary tables of each split (always in <split>_summary.md)
