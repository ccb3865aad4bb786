#!/bin/bash
# The quickstart's encoder choice on the 192-episode val split: rows r0 (tiny, random) and r1 (the
# shipped fused encoder), all three training seeds, k = 2.
. "$(dirname "$0")/common.sh"
for s in 0 1 2; do evaluate r0 $s val16 2 data.name=study; done &
for s in 0 1 2; do evaluate r1 $s val16 2 data.name=study_fusedpt; done
wait
log "done"
