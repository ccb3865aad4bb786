# Run directories: outputs/<task>/runs/<time>; resuming (ckpt_path=<run>/checkpoints/last.ckpt)
# reuses that checkpoint's run directory.
run:
  dir: ${ignav_run_dir:${ckpt_path},${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d}_${now:%H-%M-%S}}
output_subdir: ${ignav_output_subdir:${ckpt_path},${now:%Y-%m-%d_%H-%M-%S}}
sweep:
  dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d}_${now:%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
