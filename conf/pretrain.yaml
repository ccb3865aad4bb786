# `python -m ignav.pretrain`: train a per-image encoder in GridHouse on (observation, goal) view pairs
# rendered on the fly in train-split scenes, evaluate it on val-split scenes, and write Hugging Face
# weights + manifest.json to pretrain.out_dir, which `encoder.weights=<dir> encoder.pretrained=true`
# loads. Rerunning the same command after an interruption resumes from <out_dir>/checkpoint.pt.
defaults:
  - paths: default
  - sim: default
  - data: quickstart     # only its scene seed ranges (data.scenes) are read
  - encoder: tiny        # the architecture to pretrain (seeded random init unless pretrained=true)
  - logger: csv
  - hydra: default
  - _self_

task_name: pretrain
experiment_name: pretrain
seed: 0
torch_threads: 1         # as in train.yaml: one intra-op thread is fastest on a shared 2-core machine

pretrain:
  objective: pair        # pair: the encoder pretraining below; localizer: +experiment=localizer
  name: ${encoder.name}_gridhouse
  out_dir: ${paths.log_dir}/pretrain/${pretrain.name}
  seed: ${seed}
  steps: 3000
  batch_size: 64         # (observation, goal) pairs per step
  retrieval: 16          # (twin, goal) pairs per step for the InfoNCE term
  visible_share: 0.0     # share of a batch drawn from goal-in-view pairs (0: categories in equal shares)
  render_size: 64        # views are rendered at this size (64 | 128) ...
  image_size: 56         # ... and resized to this encoder input (56: 4x4 patches of 14; 126 for 128)
  places: 16             # goal views per scene bank (5 views each: goal, twin, near, mid, random)
  slots: 4               # scene banks held at once
  refresh_every: 400     # steps a bank lives (staggered: one bank is rebuilt every refresh_every/slots)
  train_scenes: {seed_start: 0, count: 100000}   # must stay inside the train split (data.scenes)
  lr: 1.0e-3             # head
  encoder_lr: 5.0e-4
  weight_decay: 0.05
  warmup: 100
  head_hidden: 256
  freeze_encoder: false  # true: train the head only (the random-encoder baseline)
  log_every: 25
  ckpt_every: 100
  progress: true
  eval:
    scenes: 8            # held-out val-split scenes (data.scenes.val.seed_start, +1, ...)
    seed: 12345

# The pretrained weights only load with this image size (manifest.json records it).
encoder:
  image_size: ${pretrain.image_size}
