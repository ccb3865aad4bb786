# @package _global_
# Pretrain the goal-fused CNN (conf/encoder/fused_cnn.yaml) in GridHouse: each (observation, goal)
# pair goes in as one 6-channel 64x64 input, and a head on its feature predicts the goal's relative
# pose, log geodesic distance, STOP and goal-in-view (no retrieval term: a fused encoder embeds no
# single image). Fresh scene banks (8 slots, one rebuilt every 5 steps) keep it from memorising
# scenes (experiments/encoders/README.md). Then train on its frozen features with
# `encoder=fused_cnn encoder.pretrained=true encoder.weights=<pretrain.out_dir>`; the shipped
# `encoder=fused_cnn_gridhouse` is this pretraining's output (its manifest holds the command).
#   python -m ignav.pretrain +experiment=pretrain_fused_cnn [data=study]
defaults:
  - override /encoder: fused_cnn
experiment_name: pretrain_fused_cnn
pretrain:
  name: fused_cnn_gridhouse
  render_size: 64
  image_size: 64
  retrieval: 0
  slots: 8
  refresh_every: 40
  lr: 2.0e-3
  encoder_lr: 2.0e-3
  ckpt_every: 250
