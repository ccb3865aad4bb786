#!/bin/bash
# Issue 12's per-round test table: every round of every DAgger run of this project, tested on the
# study's 240 test episodes at k = 1 and k = 2 (`dagger.test_rounds=all`). Each command is the
# run's own (so it resumes the finished run: same fingerprint) plus the test settings, which are
# not part of the fingerprint; only the tests run. Then two new runs: row r0's recipe (tiny, oracle
# data) through the same 3 rounds, completing {tiny, fused} x {oracle, explorer}; and r5 with
# 6x larger rounds (r5big.sh, started first), tested once it has finished.
. "$(dirname "$0")/common.sh"
TESTS="dagger.test_rounds=all dagger.test_ks=[1,2] dagger.test_episodes=$D/study/test.json.gz"
# r5's (and rowc's, cdagger's, xdagger's) round settings: 96 fresh episodes a round, 2 epochs.
ROUNDS="dagger.beta.schedule=[0.5,0.25,0] dagger.rounds=3 dagger.num_scenes=16 dagger.episodes_per_category=1 \
  dagger.num_shards=2 dagger.workers=1 dagger.eval_episodes=$D/study/val.json.gz \
  datamodule.windows_per_trajectory=proportional dagger.epochs_per_round=2"
B="datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false"
OUT=$IGNAV_ROOT/outputs
# dagger_test NAME LOG DAGGER_OVERRIDES...: run (resume) and test, unless its test table is there
dagger_test() {
  local name=$1 logf=$2; shift 2
  local dir; dir=$(printf '%s\n' "$@" | sed -n 's/^dagger.dir=//p')
  [ -f "$dir/dagger_test_rounds.md" ] && [ "$(grep -c '^| [0-9]' "$dir/dagger_test_rounds.md")" -ge 8 ] && return
  log "dagger + tests $name"
  $PY -m ignav.dagger data=study $B "$@" $ROUNDS $TESTS >> "$logf" 2>&1 || log "FAILED $name"
}
for s in 0 1 2; do  # r5: fused encoder, explorer labels (seed 0's run is rowc/xdagger)
  dir=$O/r5/s$s/dagger r0=$O/r2/s$s/train  # seed 0 ran in rowc/ (as r2's seed 0 did)
  [ $s = 0 ] && dir=$OUT/rowc/xdagger r0=$OUT/rowc/train_explorer
  dagger_test "r5 s$s" $O/r5/s$s/dagger_tests.log data.name=study_explorer_fusedpt $FUSED eval.sampling.k=2 \
    dagger.round0_ckpt=$r0 dagger.dir=$dir seed=$s
done
# fused encoder, oracle labels (experiments/dagger/'s cdagger; its weights named as then)
dagger_test cdagger $OUT/cdagger/dagger_tests.log data.name=study_fusedpt encoder=fused_cnn \
  encoder.pretrained=true encoder.weights=$OUT/pretrain/fused64_3500 eval.sampling.k=2 \
  dagger.round0_ckpt=$OUT/pretrain/row_c/train dagger.dir=$OUT/cdagger/run
# tiny, explorer labels, T = 32, greedy learner (experiments/dagger/'s xdagger)
dagger_test xdagger $OUT/xdagger/dagger_tests.log data.name=study_explorer encoder=tiny \
  datamodule.context_length=32 eval.sampling.k=1 \
  dagger.round0_ckpt=$OUT/explorer/train_explorer_t32 dagger.dir=$OUT/xdagger/run
# new: tiny, oracle labels, from row r0's seed-0 policy (T = 8, learner at k = 2)
mkdir -p $O/d_tiny_oracle/s0
dagger_test "tiny oracle" $O/d_tiny_oracle/s0/dagger.log $R0 eval.sampling.k=2 \
  dagger.round0_ckpt=$O/r0/s0/train dagger.dir=$O/d_tiny_oracle/s0/dagger seed=0
# r5big: wait for its rounds (r5big.sh), then test them
while pgrep -f "outputs/ladder/r5big/s0/dagger " > /dev/null; do sleep 30; done
bash "$(dirname "$0")/r5big.sh" $TESTS >> $O/r5big/s0/dagger_tests.log 2>&1 || log "FAILED r5big tests"
log "done"
