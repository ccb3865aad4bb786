# Goal-fused (early fusion, FGPrompt-style): observation ⊕ goal as 6 channels into one small strided
# CNN (ignav.models.fused_cnn). Each frame's features depend on its episode's goal: ignav.features
# caches them per frame with that goal (key `...fused-episode-goal...`), and the policy's goal token
# is the fused encoding of (goal, goal). Seeded random weights: train it end to end
# (`+experiment=e2e_fused_cnn`: encoder.trainable=true datamodule.source=images).
#
# Why this CNN (a 4x4 stride-4 "patchify" layer, then two 3x3 stride-2 layers, 64x64 input): end
# to end the encoder runs forward and backward on every frame, so its cost decides training speed.
# Measured side by side (encoder forward + backward, 288 frames of 64x64, one CPU thread, shared
# 2-core machine; experiments/encoders/README.md): 1186 frames/s for this one, 643 for four 3x3
# stride-2 layers 16-32-64-64, 246 for 32-64-128-128. Its last 4x4x64 map still keeps where in the
# view things are.
_target_: ignav.models.fused_cnn.FusedCNNEncoder
name: fused_cnn
layers:            # [out_channels, kernel, stride]: 64 -> 16 -> 8 -> 4
  - [32, 4, 4]
  - [64, 3, 2]
  - [64, 3, 2]
dim: 256           # Linear(4*4*64 -> dim) + LayerNorm
image_size: 64     # 64 or 128 (the store's 128x128 frames are resized, bilinear, antialiased)
pretrained: false  # true + weights=<dir>: GridHouse-pretrained (+experiment=pretrain_fused_cnn)
weights: null
seed: 0
dtype: fp32
trainable: false
augment:           # training batches only (ignav.models.augment); 0 = off
  shift: 0
  brightness: 0.0
  contrast: 0.0
  saturation: 0.0
  seed: 0          # of the per-step draws (with the global step)
