#!/bin/bash
# The privileged bound's oracle DAgger (privileged_bump.sh) was still rising at its last round
# (round 3, fixed in advance). This extends the same runs to 5 rounds (β 0 for rounds 4 and 5; the
# saved rounds are kept, as a rerun with more rounds does), tests the new rounds at k = 1, 2, and
# the round to report is then the best one on val averaged over the seeds (dagger_table.py).
. "$(dirname "$0")/common.sh"
for s in ${SEEDS:-0 1 2}; do
  dir=$O/p7dagger/s$s/dagger
  [ -f $dir/rounds/r005/test_k1/results.md ] && continue
  log "dagger p7 s$s, rounds 4-5"
  $PY -m ignav.dagger data=study $R4 "model.inputs=[goal_pose,collided]" datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false \
    "dagger.expert={kind: oracle, noise: 0.0}" eval.sampling.k=2 dagger.round0_ckpt=$O/p7/s$s/train dagger.dir=$dir \
    "dagger.beta.schedule=[0.5,0.25,0,0,0]" dagger.rounds=5 dagger.num_scenes=16 dagger.episodes_per_category=1 \
    dagger.num_shards=2 dagger.workers=1 dagger.eval_episodes=$D/study/val.json.gz \
    datamodule.windows_per_trajectory=proportional dagger.epochs_per_round=2 seed=$s \
    dagger.test_rounds=all "dagger.test_ks=[1,2]" dagger.test_episodes=$D/study/test.json.gz \
    > $O/p7dagger/s$s/dagger_more.log 2>&1 || log "FAILED dagger p7 s$s rounds 4-5"
done
log "done"
