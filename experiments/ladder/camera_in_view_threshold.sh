#!/bin/bash
# Camera only: the in-view probe's threshold for row p4i, chosen on val. The sweep says missed
# detections cost far more than false alarms, so a lower threshold (more recall) was tried beside
# the default and a higher one: 0.3, 0.5, 0.7 on the 192 val16 episodes (data_val.sh), both seeds,
# k = 2. 0.7 came out best, at the grid's edge, so 0.8 and 0.9 were added (on val as well). Then
# `THRESHOLD=<chosen> bash camera_in_view_threshold.sh test` tests the chosen one.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
P=$IGNAV_ROOT/outputs/probe/fused_s0
if [ "${1:-val}" = test ]; then
  t=${THRESHOLD:?set THRESHOLD to the threshold chosen on val, e.g. 30 for 0.3}
  for s in 0 1; do TAG=_probe_t$t evaluate p4i $s test 2 $N eval.in_view_probe=$P eval.in_view_probe_threshold=0.$t & done; wait
else
  for t in 30 50 70 80 90; do
    for s in 0 1; do TAG=_probe_t$t evaluate p4i $s val16 2 $N eval.in_view_probe=$P eval.in_view_probe_threshold=0.$t & done; wait
  done
fi
log "done"
