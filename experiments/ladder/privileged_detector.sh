#!/bin/bash
# Beside the ladder: how good must a goal detector be? The two p4i policies (the in-view bit alone)
# and the two p4b policies (bearing + in-view bit), trained exact, tested at k = 2 with a detector's
# errors laid on their input (ignav.sim.locator): missed detections (a goal in view reads as out
# of view with probability p per step), false alarms (a goal out of view reads as in view, at a
# uniform bearing, with probability q per step) and, for p4b, a coarse bearing (the centre of one
# of N bins across the view). Levels fixed before any result; p4i's first, as the bit alone is
# the least a camera must learn to say.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
run() { local row=$1 tag=$2; shift 2; for s in 0 1; do TAG=$tag evaluate $row $s test 2 $N "$@" & done; wait; }
run p4b _bins2 eval.bearing_bins=2
run p4b _bins3 eval.bearing_bins=3
for row in p4i p4b; do
  for p in 25 50; do run $row _miss$p eval.in_view_miss=0.$p; done
  for q in 05 10 20; do run $row _fa$q eval.in_view_false_alarm=0.$q; done
done
run p4b _bins5 eval.bearing_bins=5
log "done"
