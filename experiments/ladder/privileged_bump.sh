#!/bin/bash
# Issue 11's privileged bound, continued: p4 (r4 + the goal's pose) fails by `stuck` (50 of 240
# at k = 2). p7 = p4 + the bump sensor (`collided` of the previous step), then 3 DAgger rounds from
# p7 relabelled by the oracle (as r5 otherwise: 96 fresh train-scene episodes a round, β 0.5, 0.25,
# 0, 2 epochs a round, learner at k = 2), every round tested at k = 1, 2. Seeds 0, 1, 2. The oracle, not
# the store's explorer: a student that is given the goal's pose can predict the oracle's labels
# (the shortest path to a known goal), while the explorer's depend on its exploration (a first
# try with explorer labels agreed with them on 31% of the privileged policy's val states).
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in ${SEEDS:-0 1 2}; do  # seeds 1, 2: is seed 0's round-3 figure a seed's luck?
  train p7 $s $R4 "model.inputs=[goal_pose,collided]"
  for k in 2 1; do evaluate p7 $s test $k $N; done
  mkdir -p $O/p7dagger/s$s
  [ -f $O/p7dagger/s$s/dagger/dagger_test_rounds.md ] && continue
  log "dagger p7 s$s"
  p7dagger $s 3 "[0.5,0.25,0]" $O/p7dagger/s$s/dagger.log || log "FAILED dagger p7 s$s"
done
log "done"
