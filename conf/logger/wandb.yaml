# Weights & Biases. ignav.train sets the mode (offline when there is no API key or no network),
# the run id (kept in the run directory's wandb_id.txt, so a resume continues the same W&B run) and
# finishes the run at the end of each (multirun) job.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: ignav
  group: ${experiment_name}
  job_type: train
  save_dir: ${paths.output_dir}
  offline: auto   # auto | true | false
  log_model: false
  tags: [ "${experiment_name}" ]
