# The experiments/ study: the quickstart recipe scaled up so that collect + features +
# train (Transformer, BC-GRU, context sweep, seeds) + online evaluation fit a CPU budget
# (experiments/study1/README.md trains on it with datamodule.batch_size=32).
# Self-contained (not `defaults: [quickstart]`) so that later quickstart changes cannot alter it.
# Dataset spec (read by ignav.collect, ignav.features and ignav.train): scene seed ranges per split
# are disjoint (unseen test scenes).
name: study
dir: ${paths.data_dir}/${data.name}
image_size: 128
seed: 0
scenes:
  train: {seed_start: 0, count: 48}
  val: {seed_start: 100000, count: 4}
  test: {seed_start: 200000, count: 10}   # unseen scenes
episodes_per_category:   # per scene, per (path type, difficulty)
  train: 10              # 48 x 6 x 10 = 2880 train episodes
  val: 2                 # 48 val episodes
  test: 4                # 240 test episodes, 40 per (path type, difficulty)
expert:
  kind: oracle           # oracle (reads the map and goal) | explorer (maps from its own depth views)
  explorer:              # explorer settings (ignav.sim.explorer.ExplorerConfig; ignored by the oracle)
    view_range: 4.0      # the goal counts as seen once in view within this distance (m)
    trigger: in_view     # what makes the goal seen: in_view (its position) | overlap (the goal image's content)
  noise: 0.0             # probability of a random action per step (the expert then recovers)
  stop_radius: 0.25      # the expert walks to within this of the goal, turns to its heading, STOPs
  stop_region:           # where STOP is labelled (ignav.sim.experts): pose (walk to stop_radius, turn to
    kind: pose           # the goal heading, STOP) | region (STOP anywhere within radius of the goal,
    radius: 0.75         # geodesic m, heading within angle_deg of the goal heading); region settings
    angle_deg: 30.0      # are recorded in the store's expert attrs and fingerprint
  keep_failed: false     # failed expert episodes are dropped (and replaced), counted in the summary
