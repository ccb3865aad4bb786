#!/bin/bash
# Row r5's seeds 1 and 2: the same 3 DAgger rounds as seed 0 (link_existing.sh: from r2's seed-0
# policy, run last session), from r2's seed-1 and seed-2 policies. Labels: the store's expert (the
# explorer). 96 fresh train-scene episodes a round (16 scenes x 6 categories), beta 0.5, 0.25, 0,
# 2 epochs a round on the aggregate, k = 2 rollouts; the last round's policy tested at k = 2, 1.
. "$(dirname "$0")/common.sh"
X="data.name=study_explorer_fusedpt"
for s in 1 2; do
  R5D=$O/r5/s$s/dagger; mkdir -p $O/r5/s$s
  if [ ! -f $R5D/rounds/r003/round.json ]; then
    log "dagger r5 s$s"
    $PY -m ignav.dagger data=study $X $FUSED datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false \
      eval.sampling.k=2 dagger.round0_ckpt=$O/r2/s$s/train dagger.dir=$R5D "dagger.beta.schedule=[0.5,0.25,0]" \
      dagger.rounds=3 dagger.num_scenes=16 dagger.episodes_per_category=1 dagger.num_shards=2 dagger.workers=1 \
      dagger.eval_episodes=$D/study/val.json.gz datamodule.windows_per_trajectory=proportional \
      dagger.epochs_per_round=2 seed=$s > $O/r5/s$s/dagger.log 2>&1 || { log "FAILED dagger r5 s$s"; continue; }
  fi
  [ -e $O/r5/s$s/train ] || ln -s $R5D/rounds/r003/train $O/r5/s$s/train
  evaluate r5 $s test 2 $X; evaluate r5 $s test 1 $X
done
