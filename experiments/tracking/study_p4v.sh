#!/bin/bash
# Privileged training, camera-only test at study scale on the ladder's r4 recipe (explorer data with
# noise 0.1, T = 32, the shipped fused encoder frozen, transformer_small, 20 epochs): row p4v of
# ../ladder/ (model.inputs=[goal_pose_in_view]), its rollouts then taking that input from the goal
# tracker (eval.goal_source=tracker) with the tracker's stop, or the policy's own STOP.
# Choices on the 192 val episodes (../ladder/data_val.sh), test once; seed 0 also on the simulator's
# pose (the bound, and a check that the ladder's p4v was rebuilt). Every step skips itself when done.
# Run: IGNAV_ROOT=<root> bash experiments/tracking/study_p4v.sh   (about 90 min on 2 cores)
. "$(dirname "$0")/../ladder/common.sh"
L=experiments/ladder
[ -f $D/study_xnoise_fusedpt/train.zarr/zarr.json ] && [ -f $D/study_explorer_fusedpt/test.zarr/zarr.json ] || bash $L/data_fresh.sh
bash $L/data_val.sh
N="data.name=study_xnoise_fusedpt"
TRK="eval.goal_source=tracker eval.stop=tracking"
OWN="eval.goal_source=tracker eval.stop=sample"
SIM="eval.goal_source=null eval.stop=sample"
for s in 0 1; do train p4v $s $R4 "model.inputs=[goal_pose_in_view]" & done; wait
# seed 2 trains on one core while seeds 0 and 1 are validated on the other
train p4v 2 $R4 "model.inputs=[goal_pose_in_view]" &
for s in 0 1; do TAG=_trk evaluate p4v $s val16 2 $N $TRK; TAG=_own evaluate p4v $s val16 2 $N $OWN; done
wait
TAG=_trk evaluate p4v 2 val16 2 $N $TRK; TAG=_own evaluate p4v 2 val16 2 $N $OWN
# the stop with the higher val Success (mean over the seeds) is the one tested
best=$(best_tag p4v _trk _own)
log "chosen on val16: $best"
[ "$best" = _trk ] && STOP="$TRK" || STOP="$OWN"
for s in 0 1 2; do TAG=$best evaluate p4v $s test 2 $N $STOP & done; wait
TAG=_sim evaluate p4v 0 test 2 $N $SIM
log "done"
