#!/bin/bash
# Beside the ladder: row p4i is p4b with less still: only the in-view bit (`model.inputs=[goal_in_view]`),
# whether the goal is in view but not where: what a classifier of "is the goal in this view?" would
# say. Seeds 0 and 1 side by side, then test at k = 2.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do train p4i $s $R4 "model.inputs=[goal_in_view]" & done; wait
for s in 0 1; do evaluate p4i $s test 2 $N & done; wait
log "done"
