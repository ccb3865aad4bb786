#!/bin/bash
# A perfect stop a camera could give: as oracle_stop.sh, with `eval.stop=oracle_view`: STOP only in
# the expert's STOP region (within 0.75 m and facing within 30 degrees of the goal heading, where
# the view shows what the goal image shows). Test at k = 2 (folder test_k2_oracleview).
. "$(dirname "$0")/common.sh"
for row in r4o p4x p4i; do
  N="data.name=study_xov"; [ $row = p4i ] && N="data.name=study_xnoise_fusedpt"
  for s in 0 1; do TAG=_oracleview evaluate $row $s test 2 $N eval.stop=oracle_view & done; wait
done
log "done"
