#!/bin/bash
# Issue 11's privileged bound, continued: p4 (r4 + the goal's pose) fails by `stuck` (50 of 240
# at k = 2). p7 = p4 + the bump sensor (`collided` of the previous step), then 3 DAgger rounds from
# p7 relabelled by the store's expert (as r5: 96 fresh train-scene episodes a round, β 0.5, 0.25,
# 0, 2 epochs a round, learner at k = 2), every round tested at k = 1, 2. Seed 0.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
train p7 0 $R4 "model.inputs=[goal_pose,collided]"
for k in 2 1; do evaluate p7 0 test $k $N; done
mkdir -p $O/p7dagger/s0
if [ ! -f $O/p7dagger/s0/dagger/dagger_test_rounds.md ]; then
  log "dagger p7"
  $PY -m ignav.dagger data=study $R4 "model.inputs=[goal_pose,collided]" datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false \
    eval.sampling.k=2 dagger.round0_ckpt=$O/p7/s0/train dagger.dir=$O/p7dagger/s0/dagger \
    "dagger.beta.schedule=[0.5,0.25,0]" dagger.rounds=3 dagger.num_scenes=16 dagger.episodes_per_category=1 \
    dagger.num_shards=2 dagger.workers=1 dagger.eval_episodes=$D/study/val.json.gz \
    datamodule.windows_per_trajectory=proportional dagger.epochs_per_round=2 seed=0 \
    dagger.test_rounds=all "dagger.test_ks=[1,2]" dagger.test_episodes=$D/study/test.json.gz \
    > $O/p7dagger/s0/dagger.log 2>&1 || log "FAILED dagger p7"
fi
log "done"
