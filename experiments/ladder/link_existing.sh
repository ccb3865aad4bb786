#!/bin/bash
# Rows r0 (seed 0), r1 and r2 (all seeds) and r3 (seed 0) were trained and tested last session
# (experiments/encoders, experiments/explorer) with exactly the commands of rows.sh (training is
# bitwise deterministic); this links those run directories into the ladder's layout instead of
# retraining them. rows.sh skips whatever exists, so without these links it retrains them.
. "$(dirname "$0")/common.sh"
P=$IGNAV_ROOT/outputs/pretrain; C=$IGNAV_ROOT/outputs/rowc
link() { [ -e "$1" ] || { echo "missing $1 (rows.sh will rerun it)"; return; }; mkdir -p "$(dirname "$2")"; [ -e "$2" ] || ln -s "$1" "$2"; }
link $P/row_a/train $O/r0/s0/train; link $P/row_a/eval_k2 $O/r0/s0/test_k2; link $P/row_a/eval_k1 $O/r0/s0/test_k1
link $P/row_c/train $O/r1/s0/train; link $P/row_c/eval_k2 $O/r1/s0/test_k2; link $P/row_c/eval_k1 $O/r1/s0/test_k1
for s in 1 2; do
  link $C/train_s$s $O/r1/s$s/train; link $C/test_s${s}_k2 $O/r1/s$s/test_k2; link $C/test_s${s}_k1 $O/r1/s$s/test_k1
  link $C/train_explorer_s$s $O/r2/s$s/train; link $C/test_explorer_s${s}_k2 $O/r2/s$s/test_k2
done
link $C/train_explorer $O/r2/s0/train; link $C/test_explorer_k2 $O/r2/s0/test_k2; link $C/test_explorer_k1 $O/r2/s0/test_k1
link $C/train_explorer_t32 $O/r3/s0/train; link $C/test_explorer_t32_k2 $O/r3/s0/test_k2
# r5 (DAgger, a branch): 3 rounds relabelled by the explorer from r2's seed-0 policy (experiments/
# explorer/README.md section 6; 96 fresh train-scene episodes a round, beta 0.5, 0.25, 0, 2 epochs a
# round, k = 2 rollouts), the last round's policy tested at k = 2 and k = 1.
link $C/xdagger/rounds/r003/train $O/r5/s0/train
link $C/test_xdagger_r003_k2 $O/r5/s0/test_k2; link $C/test_xdagger_r003_k1 $O/r5/s0/test_k1
