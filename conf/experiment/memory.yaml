# @package _global_
# Transformer memory: context length sweep up to 64 steps on cached features,
# `python -m ignav.train -m +experiment=memory data=study datamodule.batch_size=32`
# (T = 64 is 129 tokens; the learnable positions follow datamodule.context_length, and online
# evaluation keeps the checkpoint's T unless eval.online.context_length says less).
experiment_name: memory
hydra:
  sweeper:
    params:
      datamodule.context_length: 8,16,32,64
