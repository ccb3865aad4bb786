#!/bin/bash
# Issue 35's row (3) again, with the localiser as it is now: study_p4v.sh's three policies (trained
# with the privileged in-view pose on the ladder's r4 recipe) tested camera only, their goal input
# from the goal tracker fed by `localizer=geometric` (fifth round and later; study_p4v.sh's own runs
# had the second round's). No training. The stop (the tracker's or the policy's own) is chosen
# again on the 192 val16 episodes, then the test is run once; study_gru.sh's BC-GRU policies too,
# with that stop. Tags _trk5 / _own5 beside the old ones.
# Run after study_p4v.sh: IGNAV_ROOT=<root> bash experiments/tracking/study_fifth.sh  (~30 min, 2 cores)
. "$(dirname "$0")/../ladder/common.sh"
N="data.name=study_xnoise_fusedpt"
TRK="eval.goal_source=tracker eval.stop=tracking"
OWN="eval.goal_source=tracker eval.stop=sample"
for s in 0 1 2; do [ -f "$O/p4v/s$s/train/test_accuracy.md" ] || { echo "run study_p4v.sh first"; exit 2; }; done
(for s in 0 1 2; do TAG=_trk5 evaluate p4v $s val16 2 $N $TRK; done) &
(for s in 0 1 2; do TAG=_own5 evaluate p4v $s val16 2 $N $OWN; done) &
wait
best=$(best_tag p4v _trk5 _own5)
log "chosen on val16: $best"
[ "$best" = _trk5 ] && STOP="$TRK" || STOP="$OWN"
TAG=$best evaluate p4v 0 test 2 $N $STOP & TAG=$best evaluate p4v 1 test 2 $N $STOP & wait
TAG=$best evaluate p4v 2 test 2 $N $STOP
# the BC-GRU of study_gru.sh on the same test, with the stop chosen for (3), as there
if [ -f "$O/gru_p4v/s2/train/test_accuracy.md" ]; then
  TAG=$best evaluate gru_p4v 0 test 2 $N $STOP & TAG=$best evaluate gru_p4v 1 test 2 $N $STOP & wait
  TAG=$best evaluate gru_p4v 2 test 2 $N $STOP
fi
log "done"
