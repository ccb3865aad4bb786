#!/bin/bash
# Issue 12's larger rounds: row r5's DAgger from r2's seed-0 policy with 576 fresh train-scene
# episodes a round (all 48 train scenes x 6 categories x 2) instead of 96; everything else as r5
# (explorer labels, β 0.5, 0.25, 0, 2 epochs a round on the aggregate, learner at k = 2).
# Extra arguments are passed on (dagger_tests.sh adds the test settings).
. "$(dirname "$0")/common.sh"
mkdir -p $O/r5big/s0
$PY -m ignav.dagger data=study $R2 datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false \
  eval.sampling.k=2 dagger.round0_ckpt=$O/r2/s0/train dagger.dir=$O/r5big/s0/dagger \
  "dagger.beta.schedule=[0.5,0.25,0]" dagger.rounds=3 dagger.num_scenes=48 dagger.episodes_per_category=2 \
  dagger.num_shards=2 dagger.workers=1 dagger.eval_episodes=$D/study/val.json.gz \
  datamodule.windows_per_trajectory=proportional dagger.epochs_per_round=2 seed=0 "$@"
