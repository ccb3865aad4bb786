model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch_{epoch:03d}"
  monitor: val/acc
  mode: max
  save_top_k: 1
  auto_insert_metric_name: false
# checkpoints/last.ckpt, rewritten at the end of every epoch (what `ckpt_path=` resumes from). A
# second callback because Lightning's save_last only refreshes last.ckpt when a top-k one is saved.
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  enable_version_counter: false
window_accuracy:
  _target_: ignav.callbacks.window_accuracy.WindowAccuracyReport
  output_dir: ${paths.output_dir}
  plot: true
# The goal-distance head's test report (MAE per difficulty, calibration PNG); a no-op without the head.
distance_report:
  _target_: ignav.callbacks.distance_report.DistanceReport
  output_dir: ${paths.output_dir}
  plot: true
