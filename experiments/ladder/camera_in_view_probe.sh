#!/bin/bash
# Camera only: row p4i's policies (trained with the simulator's in-view bit) tested with that bit
# from an in-view probe instead, an MLP on the policy's own frozen fused-encoder features fitted
# on the train split's frames and chosen on val (`python -m ignav.analysis.in_view_probe`); nothing
# at test time comes from the simulator but the camera. Then test at k = 2 (folder test_k2_probe).
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
P=$IGNAV_ROOT/outputs/probe/fused_s0
[ -f "$P/manifest.json" ] || $PY -m ignav.analysis.in_view_probe $D/study_xnoise_fusedpt --out $P --seed 0 > $O/probe_fit.log 2>&1
for s in 0 1; do TAG=_probe evaluate p4i $s test 2 $N eval.in_view_probe=$P & done; wait
log "done"
