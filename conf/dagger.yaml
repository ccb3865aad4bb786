# python -m ignav.dagger: DAgger rounds over an expert store. Round 0 is the store (and its policy:
# dagger.round0_ckpt, or one trained here); each round r rolls out round r-1's policy on fresh
# train-scene episodes with the expert acting with probability β_r, labels every visited state
# with the store's expert, appends the round as new shards of the training data, trains on the
# aggregate and evaluates online on the val split. Rerun the same command to resume.
#   python -m ignav.dagger data=study dagger.rounds=3 dagger.episodes_per_category=2
#   python -m ignav.dagger +experiment=dagger_smoke
# The groups are train's (the rounds train with ignav.train's machinery).
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: quickstart
  - datamodule: default
  - encoder: fused_cnn_gridhouse   # the quickstart encoder, as in train.yaml
  - model: transformer_small
  - callbacks: default
  - logger: csv
  - trainer: default
  - eval: default
  - goal: image     # DAgger keeps the goal image alone (train's default is goal=tracker)
  - hydra: default
  - optional local: default

task_name: dagger
experiment_name: dagger
seed: 0
torch_threads: 1
features_batch_size: 64

dagger:
  dir: ${paths.log_dir}/dagger/${data.name}   # the run folder (rounds, aggregate data, table); rerun to resume
  store: null            # the expert train store (round 0); null: ${data.dir}/train.zarr
  round0_ckpt: null      # round 0's policy (run dir or .ckpt, trained on that store's features); null: train it here
  rounds: 3              # DAgger rounds after round 0
  beta:                  # β_r = probability that the expert's action is executed, per step
    start: 1.0           # β_r = start * decay^r (r = 1, 2, ...)
    decay: 0.5
    schedule: null       # or one β per round, e.g. [0.5, 0.25, 0]
  expert: null           # labels: the store's expert (its data.expert); a dict here overrides keys of it
  episodes_per_category: null   # per train scene per path type x difficulty and round; null: data's train quota
  num_scenes: null       # the first N train scenes only (null: all of data.scenes.train)
  num_shards: 2          # shards per round (whole scenes each); rolled out in parallel
  workers: 1             # parallel shard rollouts (joblib processes; launcher=joblib)
  launcher: joblib       # joblib: shards run here | submitit: one cluster job per shard (pip install -e ".[slurm]")
  submitit:              # launcher=submitit only; the round waits for its shards' jobs
    cluster: null        # null: slurm where sbatch is found, else local processes | slurm | local
    folder: ${dagger.dir}/.submitit   # job logs and pickles
    timeout_min: 120
    cpus_per_task: 2
    mem_gb: 16
    partition: null
    slurm_additional: {} # more slurm_* parameters, e.g. {qos: high, account: lab}
  batch_size: 16         # environments stepping together in a shard's rollout
  train_mode: finetune   # finetune (from round r-1's checkpoint) | scratch (every round from scratch)
  epochs_per_round: 4    # finetune epochs per round (scratch and round 0 train trainer.max_epochs)
  offline_test: false    # also run ignav.train's offline test on the test split each round
  eval_episodes: null    # the val episodes (Habitat json.gz); null: ${data.dir}/val.json.gz
  eval_num_per_category: null   # val episodes per path type x difficulty (null: all)
  test_rounds: none      # none | last | all: also roll those rounds' policies out on the test episodes
                         # (for the final tables; choose settings on val): rounds/rNNN/test_kK/,
                         # dagger_test_rounds.{csv,md,png}; rerun with it to test a finished run
  test_ks: null          # top-k values of the test rollouts, e.g. [1,2]; null: eval.sampling.k
  test_episodes: null    # the test episodes (Habitat json.gz); null: ${data.dir}/test.json.gz

# What ignav.train reads (each round sets its own run directory, data folder and epochs).
train: true
test: false
build_data: false
ckpt_path: null
resume_ckpt: null
init_weights: null
