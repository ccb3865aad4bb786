# The default callbacks plus periodic online evaluation on a fixed, seeded sample of val episodes,
# with checkpoints selected on online success:   python -m ignav.train callbacks=online_eval
# Keep selecting on offline accuracy with callbacks.model_checkpoint.monitor=val/acc; add videos with
# callbacks.rollout_video.every_n_epochs=<n> (0 turns them off).
defaults:
  - default
  - _self_

online_eval:
  _target_: ignav.callbacks.online_eval.OnlineEvalCallback
  _recursive_: false   # sim._target_ names the env class the callback builds, not an object
  _convert_: all
  episodes: ${data.dir}/val.json.gz
  num_per_category: 2
  every_n_epochs: 1
  batch_size: ${eval.online.batch_size}
  k: ${eval.sampling.k}
  temperature: ${eval.sampling.temperature}
  stop: ${eval.stop}
  stop_head: ${eval.stop_head}
  stop_prob: ${eval.stop_prob}
  stop_detector: ${eval.stop_detector}
  seed: ${eval.online.seed}
  sim: ${sim}

model_checkpoint:
  monitor: val/online_success
  mode: max

rollout_video:
  _target_: ignav.callbacks.video.RolloutVideoCallback
  _recursive_: false   # sim._target_ names the env class the callback builds, not an object
  _convert_: all
  episodes: ${data.dir}/val.json.gz
  output_dir: ${paths.output_dir}
  num_episodes: 2
  every_n_epochs: 0       # 0: no videos during training
  k: ${eval.sampling.k}
  temperature: ${eval.sampling.temperature}
  stop: ${eval.stop}
  stop_head: ${eval.stop_head}
  stop_prob: ${eval.stop_prob}
  stop_detector: ${eval.stop_detector}
  seed: ${eval.online.seed}
  sim: ${sim}
