model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch_{epoch:03d}"
  monitor: val/acc
  mode: max
  save_top_k: 1
  save_last: true
  auto_insert_metric_name: false
window_accuracy:
  _target_: ignav.callbacks.window_accuracy.WindowAccuracyReport
  output_dir: ${paths.output_dir}
  plot: true
