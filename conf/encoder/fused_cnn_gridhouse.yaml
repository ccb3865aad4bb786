# The goal-fused CNN pretrained in GridHouse by `python -m ignav.pretrain +experiment=pretrain_fused_cnn`
# (train-split scenes, 64x64 views, 3500 steps), shipped in ignav/assets/encoders/fused_cnn_gridhouse/
# (1.3 MB); its manifest.json holds the objective, scenes, steps, held-out metrics and the exact
# command that built it. Frozen, it is row (c) of experiments/encoders/README.md: on the study's
# 240 unseen-scene test episodes its policies succeed 7.1-9.6% at k=2 (3 training seeds) against
# 1.2-3.3% for the random `tiny` encoder.
defaults:
  - fused_cnn
  - _self_
name: fused_cnn_gridhouse
pretrained: true
weights: ignav:encoders/fused_cnn_gridhouse   # ignav:<path> = a directory under ignav/assets/
image_size: 64                                # the size it was pretrained at (checked against the manifest)
