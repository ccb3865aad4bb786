#!/bin/bash
# Rows on the overlap explorer's data (data_overlap.sh: the explorer's goal counts as seen once the
# goal image's content is in view): r4o is r4's recipe on it, camera only; p4x adds the overlap bit
# (`model.inputs=[goal_overlap]`), now the very switch the expert's labels turn on. Seeds 0 and 1
# side by side, then test at k = 2.
. "$(dirname "$0")/common.sh"
R4O="data.name=study_xov $FUSED datamodule.context_length=32"
N="data.name=study_xov"
for s in 0 1; do train r4o $s $R4O & done; wait
for s in 0 1; do train p4x $s $R4O "model.inputs=[goal_overlap]" & done; wait
for s in 0 1; do evaluate r4o $s test 2 $N & done; wait
for s in 0 1; do evaluate p4x $s test 2 $N & done; wait
log "done"
