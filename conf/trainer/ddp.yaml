# Lightning DDP: the same path for CPU (gloo, e.g. `trainer.accelerator=cpu trainer.devices=2`),
# multi-GPU and multi-node (`trainer.num_nodes=N` under SLURM) runs.
defaults:
  - default
strategy: ddp
accelerator: auto
devices: 2
num_nodes: 1
sync_batchnorm: false
