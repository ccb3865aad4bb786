#!/bin/bash
# Rows r0-r3 of the ladder: 3 training seeds each, tested online on the study's 240 test episodes at
# k = 2 and k = 1 (eval seed 0). Rows r4+ are in rows_more.sh (they need data_noise.sh first).
. "$(dirname "$0")/common.sh"
for s in 0 1 2; do
  train r0 $s $R0; train r1 $s $R1; train r2 $s $R2; train r3 $s $R3
done
for s in 0 1 2; do for k in 2 1; do
  evaluate r0 $s test $k data.name=study; evaluate r1 $s test $k data.name=study_fusedpt
  evaluate r2 $s test $k data.name=study_explorer_fusedpt; evaluate r3 $s test $k data.name=study_explorer_fusedpt
done; done
log "done"
