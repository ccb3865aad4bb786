#!/bin/bash
# A larger val split for the ladder's choices: 16 val scenes (the study's 4 and 12 more from the
# same val seed range, disjoint from train and test) x 6 categories x 2 = 192 episodes. Only the
# episodes are used (online evaluation); the oracle collects them as for the study.
. "$(dirname "$0")/common.sh"
mkdir -p $O
[ -f $D/study_val16/val.json.gz ] || $PY -m ignav.collect data=study data.name=study_val16 data.scenes.val.count=16 \
  split=val workers=1 progress=false > $O/collect_val16.log 2>&1 || log "FAILED collect val16"
log "done"
