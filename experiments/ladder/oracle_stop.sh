#!/bin/bash
# What a perfect stop buys: the camera-only r4o, the overlap-bit p4x and the in-view-bit p4i,
# tested with `eval.stop=oracle` (privileged: STOP exactly when a STOP would succeed, the simulator
# says; the policy's own STOP is never taken). Test at k = 2 (folder test_k2_oraclestop).
. "$(dirname "$0")/common.sh"
for row in r4o p4x p4i; do
  N="data.name=study_xov"; [ $row = p4i ] && N="data.name=study_xnoise_fusedpt"
  for s in 0 1; do TAG=_oraclestop evaluate $row $s test 2 $N eval.stop=oracle & done; wait
done
log "done"
