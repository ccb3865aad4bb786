# The quickstart dataset: small enough that collect + features + train + test fit in ~15 min on 2 cores.
# Dataset spec (read by ignav.collect): scene seed ranges per split are disjoint (unseen test scenes).
name: quickstart
dir: ${paths.data_dir}/${data.name}
image_size: 128
seed: 0
scenes:
  train: {seed_start: 0, count: 48}
  val: {seed_start: 100000, count: 2}
  test: {seed_start: 200000, count: 8}
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 4
  val: 1
  test: 2
expert:
  kind: oracle           # oracle (reads the map and goal) | explorer (maps from its own depth views)
  explorer:              # explorer settings (ignav.sim.explorer.ExplorerConfig; ignored by the oracle)
    view_range: 4.0      # the goal counts as seen once in view within this distance (m)
  noise: 0.0             # probability of a random action per step (the expert then recovers)
  stop_radius: 0.25      # the expert walks to within this of the goal, turns to its heading, STOPs
  keep_failed: false     # failed expert episodes are dropped (and replaced), counted in the summary
# --- DataModule (ignav.data.datamodule.TrajectoryDataModule) -------------------------------------
context_length: 8          # window length T
batch_size: 16
num_workers: 0             # features are in memory: worker processes only add overhead
path_types: [straight, curved]
difficulties: [easy, medium, hard]
source: features           # features (cached) | images (encode on the fly; benchmarks only)
build: true                # ignav.train first builds missing stores/features of this dataset
features_batch_size: 64
datamodule:
  _target_: ignav.data.datamodule.TrajectoryDataModule
  dir: ${data.dir}
  context_length: ${data.context_length}
  batch_size: ${data.batch_size}
  num_workers: ${data.num_workers}
  path_types: ${data.path_types}
  difficulties: ${data.difficulties}
  source: ${data.source}
  seed: ${seed}
