# python -m ignav.evaluate: online rollouts of a checkpoint, the expert or a random agent on test episodes.
#   python -m ignav.evaluate ckpt_path=outputs/train/<run>            # one learned agent (k=2)
#   python -m ignav.evaluate agent=expert                              # or agent=random
#   python -m ignav.evaluate ckpts='{ours: runs/a, BC-GRU: runs/b}' baselines=[expert,random]
#   python -m ignav.evaluate -m ckpt_path=runs/a sampling.k=1,2,3,4   # one row per job + sweep.md
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - eval: default
  - logger: wandb
  - optional local: default

task_name: evaluate
experiment_name: evaluate   # W&B group
agent: learned          # learned | expert | random (ignored when ckpts is given)
ckpt_path: null         # .ckpt, or a run dir of `python -m ignav.train` (its best checkpoint, as its test used)
label: null             # row label of the single agent (default: ours / expert / random)
ckpts: null             # several learned rows at once: {label: run dir or .ckpt}  (labels: no '=' or ':')
baselines: []           # extra rows: [expert, random]
episodes: null          # Habitat json.gz or a store (*.zarr; its json.gz beside it); null: ${data.dir}/test.json.gz
num_per_category: null  # seeded random sample of N episodes per path type x difficulty (null: all)
batch_size: ${eval.online.batch_size}  # environments stepping together (results do not depend on it)
context_length: ${eval.online.context_length}  # FIFO length T (null: the checkpoint's T; larger than the model's is an error)
sampling:
  k: ${eval.sampling.k}  # top-k sampling; 1 = greedy
  temperature: ${eval.sampling.temperature}
seed: ${eval.online.seed}  # per-episode RNG = f(seed, episode_id)
device: auto            # auto | cpu | cuda
num_threads: null       # torch CPU threads (null: torch's default; 1 is fastest on a busy shared CPU)
progress: true
bootstrap:
  num_resamples: ${eval.online.bootstrap_resamples}  # 95% percentile bootstrap CIs
video:
  num_episodes: 4       # episodes with a video and a final-path PNG (0: none)
  format: gif           # gif | mp4 (needs imageio-ffmpeg) | auto
  fps: 8
  path_png: true

hydra:
  job:
    chdir: false
  run:
    dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d}_${now:%H-%M-%S}
  sweep:
    dir: ${paths.log_dir}/${task_name}/multiruns/${now:%Y-%m-%d}_${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    sweep_table:
      _target_: ignav.eval.tables.SweepTable
