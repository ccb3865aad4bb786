#!/bin/bash
# What a perfect stop buys: the camera-only r4o, the overlap-bit p4x and the in-view-bit p4i, tested
# with a privileged stop rule (the policy's own STOP is never taken), at k = 2:
#   oracle_stop.sh oracle       `eval.stop=oracle`: STOP exactly when a STOP would succeed, the
#                               simulator says (folder test_k2_oraclestop)
#   oracle_stop.sh oracle_view  `eval.stop=oracle_view`: only within 0.75 m and facing within 30
#                               degrees of the goal heading, where the view shows what the goal image
#                               shows (folder test_k2_oracleview)
#   oracle_stop.sh oracle_seen  `eval.stop=oracle_seen`: wherever a STOP would succeed, once the goal
#                               image's content has been in view this episode (folder
#                               test_k2_oracleseen)
# ROWS and SEEDS (default "r4o p4x p4i" and "0 1") pick the checkpoints, e.g. ROWS=r4o SEEDS=0.
. "$(dirname "$0")/common.sh"
case "$1" in
  oracle) tag=_oraclestop ;;
  oracle_view) tag=_oracleview ;;
  oracle_seen) tag=_oracleseen ;;
  *) echo "usage: oracle_stop.sh oracle|oracle_view|oracle_seen" >&2; exit 2 ;;
esac
for row in ${ROWS:-r4o p4x p4i}; do
  N="data.name=study_xov"; [ $row = p4i ] && N="data.name=study_xnoise_fusedpt"
  for s in ${SEEDS:-0 1}; do TAG=$tag evaluate $row $s test 2 $N eval.stop=$1 & done; wait
done
log "done"
