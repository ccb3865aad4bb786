#!/bin/bash
# Rows r4, r6, r7 of the ladder (after data_noise.sh and data_val.sh). r4: noisy explorer data;
# r6: the goal-distance head, its stop rule chosen on the 192-episode val split; r7: + the collided
# input. Row r5 (DAgger) is a branch from r2's seed 0, run last session (link_existing.sh;
# dagger_r4.sh runs it from r4 instead, when there is time). Test k = 2 first, then k = 1.
. "$(dirname "$0")/common.sh"
while pgrep -f "experiments/ladder/data_noise.sh" > /dev/null; do sleep 20; done
while pgrep -f "hydra.run.dir=$O/r4/s0/train" > /dev/null; do sleep 20; done  # a run left by an earlier copy
VAL="episodes=$D/study_val16/val.json.gz"
N="data.name=study_xnoise_fusedpt"
for s in 0 1 2; do train r4 $s $R4; done
for s in 0 1 2; do evaluate r4 $s test 2 $N; done
# r6: + the goal-distance head (auxiliary loss weight 1); the stop rule is chosen on val (seed 0).
for s in 0 1 2; do train r6 $s $R4 model.distance_weight=1.0; done
for rule in sample argmax head; do
  dir=$O/r6/s0/val16_$rule
  [ -f $dir/results.md ] || $PY -m ignav.evaluate $EVAL $N ckpt_path=$O/r6/s0/train eval.sampling.k=2 eval.stop=$rule \
    $VAL hydra.run.dir=$dir > $dir.log 2>&1
done
RULE=$(python experiments/ladder/best_rule.py $O/r6/s0 sample argmax head 2>> $O/r6/s0/val16_rules.txt)
log "r6 stop rule on val: $RULE"
for s in 0 1 2; do evaluate r6 $s test 2 $N eval.stop=$RULE; done
# r7: + the collided bit of the previous step as an input (with r6's head and stop rule).
for s in 0 1 2; do train r7 $s $R4 model.distance_weight=1.0 "model.inputs=[collided]"; done
for s in 0 1 2; do evaluate r7 $s test 2 $N eval.stop=$RULE; done
for s in 0 1 2; do evaluate r4 $s test 1 $N; evaluate r6 $s test 1 $N eval.stop=$RULE; evaluate r7 $s test 1 $N eval.stop=$RULE; done
log "done"
