#!/bin/bash
# Camera only on the overlap explorer's data: row p4x's policies (trained with the simulator's
# overlap bit, the expert's own switch) tested with that bit from a probe fitted on the xov train
# frames' frozen fused-encoder features to say it (`python -m ignav.analysis.in_view_probe --input
# goal_overlap`, epoch chosen on val), at the default threshold 0.5 (not tuned). Test at k = 2
# (folder test_k2_probe).
. "$(dirname "$0")/common.sh"
N="data.name=study_xov"
P=$IGNAV_ROOT/outputs/probe/xov_overlap_s0
[ -f "$P/manifest.json" ] || $PY -m ignav.analysis.in_view_probe $D/study_xov --out $P --seed 0 --input goal_overlap > $O/probe_xov_fit.log 2>&1
for s in 0 1; do TAG=_probe evaluate p4x $s test 2 $N eval.in_view_probe=$P & done; wait
log "done"
