# python -m ignav.features: cache frozen-encoder features in the trajectory stores of a dataset.
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - encoder: fused_cnn_gridhouse   # the quickstart encoder, as in train.yaml; paper: encoder=dinov2_vitb14_reg
  - goal: none     # no policy to train here (conf/goal/none.yaml)
  - hydra: default

task_name: features
split: all        # train | val | test | all
store: null       # an explicit store path (or shard folder) instead of ${data.dir}/<split>.zarr
batch_size: 64
device: auto      # auto (cuda if available) | cpu | cuda
progress: true    # a progress bar per store
