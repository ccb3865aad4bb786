#!/bin/bash
# Rows (1) and (1)+(2) of issue 35 at study scale: the localiser's answer as the policy's input
# (model.inputs=[goal_estimate], geometric, cached per store on the first run) on the ladder's r4
# recipe, with its own STOP (1) or the tracker's stop (1)+(2). The stop is chosen on val16
# (seed 0 both ways, then the chosen one for seeds 1, 2), and the test run once.
# Run after study_p4v.sh: IGNAV_ROOT=<root> bash experiments/tracking/study_estimate.sh
. "$(dirname "$0")/../ladder/common.sh"
N="data.name=study_xnoise_fusedpt"
I="model.inputs=[goal_estimate]"
train est 0 $R4 "$I"   # alone: it fills the estimate cache the other seeds read
train est 1 $R4 "$I" & train est 2 $R4 "$I" &
TAG=_trk evaluate est 0 val16 2 $N eval.stop=tracking; TAG=_own evaluate est 0 val16 2 $N eval.stop=sample
wait
best=$(python - "$O/est/s0" <<'PY'
import json, sys
def success(tag):
    return json.load(open(f"{sys.argv[1]}/val16_k2{tag}/summary.json"))["agents"].popitem()[1][-1]["success"]
print(max(["_trk", "_own"], key=success))
PY
)
log "chosen on val16 (seed 0): $best"
[ "$best" = _trk ] && STOP=tracking || STOP=sample
for s in 1 2; do TAG=$best evaluate est $s val16 2 $N eval.stop=$STOP & done; wait
for s in 0 1 2; do TAG=$best evaluate est $s test 2 $N eval.stop=$STOP & done; wait
# row (1) alone (its own STOP) as a row of its own, whichever stop was chosen: val16 and test
for s in 0 1 2; do TAG=_own evaluate est $s val16 2 $N eval.stop=sample; done
for s in 0 1 2; do TAG=_own evaluate est $s test 2 $N eval.stop=sample & done; wait
log "done"
