# `python -m ignav.train`: fit + test. With no arguments it runs the quickstart setting, building the
# quickstart stores and features first when they are missing (build_data). A named setting:
# `python -m ignav.train +experiment=<name>` (conf/experiment/).
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - datamodule: default
  - encoder: fused_cnn_gridhouse   # the shipped GridHouse-pretrained goal-fused CNN (experiments/ladder)
  - model: transformer_small
  - callbacks: default
  - logger: wandb
  - trainer: default
  - eval: default
  - goal: tracker     # privileged training, camera-only test; goal=image: the goal image only
  - hydra: default
  - optional local: default

task_name: train
experiment_name: quickstart   # W&B group; each experiment sets its own
seed: 0
# Intra-op CPU threads for torch (null: torch's default, one per core). 1 is fastest for these small
# models on a shared 2-core machine: multi-threaded kernels collapse when the cores are contended.
torch_threads: 1
train: true
test: true
build_data: true           # first build the missing stores/features of ${data.name} (collect + features)
verbose: false             # true: W&B banner and history, Lightning model summary, collect tables
features_batch_size: 64    # images per encoder batch when build_data caches features
# Resume: ckpt_path=<run>/checkpoints/last.ckpt continues that run (its config, run dir, W&B id).
ckpt_path: null
# Fine-tune: init_weights=<run dir or .ckpt> starts from its weights (new optimiser, epoch 0).
init_weights: null
resume_ckpt: ${ckpt_path}  # conf/hydra/default.yaml: a resumed run keeps its run directory

hydra:
  callbacks:            # a multirun that sweeps eval.* settings would train the same model again
    eval_sweep_guard:
      _target_: ignav.eval.eval_sweep.EvalSweepGuard
