#!/bin/bash
# Row r4o's data: r4's (the exploring expert, action noise 0.1 in the train split, clean val and
# test), but the explorer's goal counts as seen once the goal image's content is in view
# (`data.expert.explorer.trigger=overlap`) instead of the goal position: a switch a camera can see.
# Then the shipped fused encoder's features, as for study_xnoise_fusedpt.
. "$(dirname "$0")/common.sh"
X="data=study data.name=study_xov data.expert.kind=explorer data.expert.explorer.trigger=overlap"
for split in train val test; do
  [ -f $D/study_xov/${split}_summary.json ] && continue
  noise=0.0; [ $split = train ] && noise=0.1
  log "collect overlap explorer $split (noise $noise)"
  $PY -m ignav.collect $X data.expert.noise=$noise split=$split workers=1 progress=false \
    hydra.run.dir=$O/collect_xov_$split > $O/collect_xov_$split.log 2>&1 || { log "FAILED collect $split"; exit 1; }
done
log "features"
$PY -m ignav.features data=study data.name=study_xov $FUSED hydra.run.dir=$O/features_xov > $O/features_xov.log 2>&1 || log "FAILED features"
log "done"
