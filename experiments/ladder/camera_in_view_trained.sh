#!/bin/bash
# Camera only, trained as tested: row p4ip is p4i trained with its in-view bit from the in-view
# probe of camera_in_view_probe.sh on every training frame (`datamodule.in_view_probe`), so the
# policy learns to act on what its camera's detector says; tested with the same probe
# (`eval.in_view_probe`) at k = 2. Seeds 0 and 1 side by side.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
P=$IGNAV_ROOT/outputs/probe/fused_s0
[ -f "$P/manifest.json" ] || { log "no probe at $P: run camera_in_view_probe.sh first"; exit 1; }
for s in 0 1; do train p4ip $s $R4 "model.inputs=[goal_in_view]" datamodule.in_view_probe=$P & done; wait
for s in 0 1; do evaluate p4ip $s test 2 $N eval.in_view_probe=$P & done; wait
log "done"
