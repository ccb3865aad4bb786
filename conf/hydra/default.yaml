# One convention for every app (train, evaluate, collect, features):
#   a run       -> outputs/<task_name>/runs/<date>_<time>
#   a multirun  -> outputs/<task_name>/multiruns/<date>_<time>/<job number>
# The working directory is never changed. An app that resumes (train: `resume_ckpt` follows its
# ckpt_path=<run>/checkpoints/last.ckpt) writes into that checkpoint's run directory instead, and
# keeps the run's original .hydra/ files beside a .hydra/resume-<time>/ of its own.
run:
  dir: ${ignav_run_dir:${oc.select:resume_ckpt,null},${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d}_${now:%H-%M-%S}}
output_subdir: ${ignav_output_subdir:${oc.select:resume_ckpt,null},${now:%Y-%m-%d_%H-%M-%S}}
sweep:
  dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d}_${now:%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  # Notes what of the run directory exists before the job, so a refused command takes back exactly
  # what it added (ignav.utils.run_dirs.discard_refused_run_dir).
  run_dir_guard:
    _target_: ignav.utils.run_dirs.RunDirGuard
  # A cluster sweep that cannot start (hydra-submitit-launcher not installed, no `srun`) is refused
  # in one `error:` line before anything is written (ignav/utils/launch.py).
  launcher_check:
    _target_: ignav.utils.launch.LauncherCheck
