# `python -m ignav.stop_detector`: train a camera-only stop detector (ignav.models.stop_detector):
# a goal-fused CNN + head saying whether the view is inside the STOP region of the goal image's pose
# (within detector.region.radius m, facing within angle_deg of the goal heading), from view pairs
# rendered around goal poses in train-split scenes (ignav.data.stop_pairs). It evaluates on held-out
# val-split scenes and writes detector.pt + manifest.json to detector.out_dir, which
# `python -m ignav.evaluate eval.stop=detector eval.stop_detector.path=<dir>` uses to STOP.
# Rerunning the same command after an interruption resumes from <out_dir>/checkpoint.pt, and
# rerunning a finished one with a larger detector.steps continues it from there.
defaults:
  - paths: default
  - sim: default
  - data: quickstart     # only its scene seed ranges (data.scenes) are read
  - encoder: fused_cnn_gridhouse   # the CNN's start: the GridHouse-pretrained goal-fused CNN
  - logger: csv
  - hydra: default
  - _self_

task_name: stop_detector
experiment_name: stop_detector
seed: 0
torch_threads: 1         # as in train.yaml: one intra-op thread is fastest on a shared 2-core machine

detector:
  name: stop_detector
  out_dir: ${paths.log_dir}/stop_detector/${detector.name}
  seed: ${seed}
  steps: 3000
  batch_size: 64
  hidden: 256            # the head's hidden width
  lr: 1.0e-3             # head
  encoder_lr: 5.0e-4     # the CNN
  weight_decay: 0.05
  warmup: 100
  region:                # the target (ignav.sim.experts.StopRegion; eval.stop=oracle_view's region)
    radius: 0.75         # metres (geodesic)
    angle_deg: 30.0      # heading within this of the goal's
  pairs:                 # ignav.data.stop_pairs.StopPairConfig
    goals_per_scene: 8
    near: 16             # views per goal within near_radius (m) ...
    near_radius: 2.0
    behind: 12           # ... on the way in along the goal's line of sight, behind_range m back ...
    behind_range: [0.5, 5.0]
    room: 8              # ... anywhere in the goal's room ...
    far: 4               # ... anywhere in the scene ...
    lookalike: 0         # ... and at the goal image's look-alike places >= 2 m away (hard negatives)
    scenes_per_chunk: 16 # scenes rendered at a time; their steps take one shuffled pass over them
  train_scenes: {seed_start: 0, count: 100000}   # must stay inside the train split (data.scenes)
  eval:
    scenes: 16           # held-out val-split scenes (data.scenes.val.seed_start, +1, ...)
    seed: 12345
  log_every: 25
  ckpt_every: 200
  progress: true

encoder:
  trainable: true        # the detector trains its CNN with the head
