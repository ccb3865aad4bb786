# Weights & Biases, offline by default (no network use): `logger.wandb.offline=false` logs online
# (after `wandb login`). The apps set the mode, the job type (train / evaluate) and the run id (kept
# in the run directory's wandb_id.txt, so a resume continues the same W&B run), and finish the run
# at the end of each (multirun) job.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: ignav
  group: ${experiment_name}
  job_type: train
  save_dir: ${paths.output_dir}
  offline: true   # true: logged under the run dir (`wandb sync` uploads it later); false: online
  log_model: false
  tags: [ "${experiment_name}" ]
