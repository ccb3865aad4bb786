# python -m ignav.evaluate: online rollouts of a checkpoint, the expert or a random agent on test episodes.
#   python -m ignav.evaluate ckpt_path=outputs/train/runs/<run>        # one learned agent (k=2)
#   python -m ignav.evaluate agent=expert                              # or agent=random / random_no_stop
#   python -m ignav.evaluate ckpts='{ours: runs/a, BC-GRU: runs/b}' baselines=[expert,random]
#   python -m ignav.evaluate -m ckpt_path=runs/a eval.sampling.k=1,2,3,4   # a row per job + sweep.md
#   python -m ignav.evaluate -m +experiment=ablate_topk ckpt_path=runs/a   # the same, named
#   python -m ignav.evaluate -m ckpt_path=runs/a eval.stop=sample,argmax   # the stop rules
# Sampling, stop rule, seed, batch size, context length and bootstrap are the eval.* settings
# (ignav/schema/eval.py: each one's default, range and meaning).
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - eval: default
  - logger: wandb
  - goal: none     # no policy to train here (conf/goal/none.yaml)
  - hydra: default
  - optional local: default

task_name: evaluate
experiment_name: evaluate   # W&B group
agent: learned          # learned | expert | random | random_no_stop (ignored when ckpts is given)
ckpt_path: null         # .ckpt, or a run dir of `python -m ignav.train` (its best checkpoint, as its test used)
label: null             # row label of the single agent (default: ours / expert / random)
ckpts: null             # several learned rows at once: {label: run dir or .ckpt}  (labels: no '=' or ':')
baselines: []           # extra rows: [expert, random, random_no_stop]
episodes: null          # Habitat json.gz or a store (*.zarr; its json.gz beside it); null: ${data.dir}/test.json.gz
num_per_category: null  # seeded random sample of N episodes per path type x difficulty (null: all)
device: auto            # auto | cpu | cuda
num_threads: null       # torch CPU threads (null: torch's default; 1 is fastest on a busy shared CPU)
progress: true
verbose: false          # true: the W&B banner and end-of-run history
video:
  num_episodes: 4       # episodes with a video and a final-path PNG (0: none)
  format: gif           # gif | mp4 (needs imageio-ffmpeg) | auto
  fps: 8
  path_png: true

hydra:
  callbacks:            # after a multirun: sweep.md / sweep.csv, a row per (job, agent)
    sweep_table:
      _target_: ignav.eval.tables.SweepTable
