# @package _global_
# Train ColumnNet (ignav.models.column_net) for `localizer=learned`: per image column, log wall
# depth and a descriptor, from the renderer's free dense targets (ignav.data.column_pairs: every
# column's perpendicular depth and the column correspondences its hit points give) in train-split
# scenes; held-out figures on val-split scenes. The learned localiser runs the geometric one's
# rigid fit on its outputs. The shipped ignav/assets/localizers/column_net_gridhouse/ is this
# training's output (its manifest holds the exact command).
#   python -m ignav.pretrain +experiment=localizer
experiment_name: localizer
pretrain:
  objective: localizer       # ignav.localize.trainer (not the encoder pretraining)
  name: column_net_gridhouse
  steps: 6000
  scenes_per_step: 2         # one batch: pairs_per_scene (goal, view) pairs in each of these scenes
  pairs_per_scene: 12
  lr: 2.0e-3
  lr_halve_every: 2000
  weight_decay: 1.0e-4
  warmup: 100
  temperature: 0.1           # of the InfoNCE over columns (unit descriptors, cosine similarity)
  match_weight: 1.0          # InfoNCE against the depth term's weight 1
  net: {rows: 64, channels: [16, 32, 32], hidden: 64, column_layers: 2, kernel: 5, desc_dim: 16}
  pairs: {towards: 0.8, near_wall: 0.25, near_wall_m: 0.75, match_m: 0.05}
  log_every: 50
  ckpt_every: 200
  eval:
    scenes: 8                # held-out val-split scenes (data.scenes.val.seed_start, +1, ...)
    seed: 12345
    column_pairs: 24         # column pairs per held-out scene (depth error, column match)
    goals_per_scene: 12      # localiser pairs: 3 views around each of these goals per scene
