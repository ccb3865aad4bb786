#!/bin/bash
# The BC-GRU on study_p4v.sh's recipe (the ladder's r4 + the in-view pose; model=gru, lr 5e-4 as the
# ladder's gru row), tested camera only with the stop study_p4v.sh chose on val (STOP=_trk or _own).
# Run after study_p4v.sh: IGNAV_ROOT=<root> STOP=_trk bash experiments/tracking/study_gru.sh
. "$(dirname "$0")/../ladder/common.sh"
N="data.name=study_xnoise_fusedpt"
case "${STOP:?set STOP to the tag study_p4v.sh chose: _trk or _own}" in
  _trk) S="eval.goal_source=tracker eval.stop=tracking" ;;
  _own) S="eval.goal_source=tracker eval.stop=sample" ;;
  *) echo "STOP must be _trk or _own"; exit 2 ;;
esac
G="model=gru model.optimizer.lr=5e-4"
for s in 0 1; do train gru_p4v $s $R4 $G "model.inputs=[goal_pose_in_view]" & done; wait
train gru_p4v 2 $R4 $G "model.inputs=[goal_pose_in_view]" &
for s in 0 1; do TAG=$STOP evaluate gru_p4v $s val16 2 $N $S; done
wait
TAG=$STOP evaluate gru_p4v 2 val16 2 $N $S
for s in 0 1 2; do TAG=$STOP evaluate gru_p4v $s test 2 $N $S & done; wait
log "done"
