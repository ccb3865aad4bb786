#!/bin/bash
# Beside the ladder: row p4b is p4v with less: only cos and sin of the goal's bearing and the in-view
# bit while the goal is in view (`model.inputs=[goal_bearing_in_view]`), no distance, no goal
# heading: where in the view the goal is, as a detector would say. Seeds 0 and 1 side by side, then
# test at k = 2.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do train p4b $s $R4 "model.inputs=[goal_bearing_in_view]" & done; wait
for s in 0 1; do evaluate p4b $s test 2 $N & done; wait
log "done"
