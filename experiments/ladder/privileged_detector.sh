#!/bin/bash
# Beside the ladder: how good must a goal detector be? The two p4b policies (bearing + in-view bit,
# trained exact) tested at k = 2 with a detector's errors laid on their input (ignav.sim.locator):
# a coarse bearing (the centre of one of N bins across the view), missed detections (a goal in view
# reads as out of view with probability p per step) and false alarms (a goal out of view reads as
# in view, at a uniform bearing, with probability q per step). Levels fixed before any result.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
run() { local tag=$1; shift; for s in 0 1; do TAG=$tag evaluate p4b $s test 2 $N "$@" & done; wait; }
for n in 2 3 5; do run _bins$n eval.bearing_bins=$n; done
for p in 25 50; do run _miss$p eval.in_view_miss=0.$p; done
for q in 02 05 10 20; do run _fa$q eval.in_view_false_alarm=0.$q; done
log "done"
