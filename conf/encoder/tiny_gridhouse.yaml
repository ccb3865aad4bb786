# `tiny` pretrained in GridHouse by `python -m ignav.pretrain` (train-split scenes, 64x64 views), shipped
# in ignav/assets/encoders/tiny_gridhouse/; its manifest.json holds the objective, scenes, steps,
# held-out metrics and the exact command that rebuilt it.
defaults:
  - tiny
  - _self_
name: tiny_gridhouse
pretrained: true
weights: ignav:encoders/tiny_gridhouse   # ignav:<path> = a directory under ignav/assets/
image_size: 56                           # the size it was pretrained at (checked against the manifest)
