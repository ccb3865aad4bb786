#!/bin/bash
# Beside the ladder: the in-view bound on r4's recipe. Row p4v is p4 with the goal's pose given only
# while the goal is in view (`model.inputs=[goal_pose_in_view]`, +experiment=privileged_in_view):
# what an encoder that located a visible goal perfectly could give the policy. Seeds 0 and 1 side by
# side (one core each), then test at k = 2 and k = 1.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do train p4v $s $R4 "model.inputs=[goal_pose_in_view]" & done; wait
for s in 0 1; do (for k in 2 1; do evaluate p4v $s test $k $N; done) & done; wait
log "done"
