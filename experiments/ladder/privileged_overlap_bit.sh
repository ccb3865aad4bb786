#!/bin/bash
# Beside the ladder: row p4o is p4i with a bit a camera can answer: `model.inputs=[goal_overlap]`,
# whether the goal image's content is in view (ignav.sim.visibility.view_overlap >= OVERLAP_SEEN),
# in place of whether the goal position is. Same data (r4's, the explorer's switch still at "in
# view"), same recipe. Seeds 0 and 1 side by side, then test at k = 2.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do train p4o $s $R4 "model.inputs=[goal_overlap]" & done; wait
for s in 0 1; do evaluate p4o $s test 2 $N & done; wait
log "done"
