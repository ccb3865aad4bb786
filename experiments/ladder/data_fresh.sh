#!/bin/bash
# On an empty IGNAV_ROOT: the data row r4's recipe needs, and nothing more (about 35 min on 2 cores).
# - data/study/test.json.gz, the 240 test episodes every row is evaluated on (oracle collection);
# - data/study_explorer{,_fusedpt} val and test: the clean explorer stores that r3/r4 validate and
#   test on offline, and their features from the shipped fused encoder;
# - then data_noise.sh: r4's train split (explorer + noise 0.1) and its features.
# The clean explorer train split (r2, r3) is not built here. Each step skips itself when done.
. "$(dirname "$0")/common.sh"
mkdir -p $O
bash "$(dirname "$0")/data_noise.sh" collect &  # the longest step (23 min), on the other core
X="data=study data.name=study_explorer data.expert.kind=explorer"
[ -f $D/study/test_summary.json ] || { log "collect study test (oracle)"
  $PY -m ignav.collect data=study split=test workers=1 progress=false > $O/collect_study_test.log 2>&1 ||
    { log "FAILED collect study test"; exit 1; }; }
for split in val test; do
  [ -f $D/study_explorer/${split}_summary.json ] && continue
  log "collect explorer $split"
  $PY -m ignav.collect $X split=$split workers=1 progress=false > $O/collect_explorer_$split.log 2>&1 ||
    { log "FAILED collect explorer $split"; exit 1; }
done
F=$D/study_explorer_fusedpt
for split in val test; do  # the explorer stores' frames, with features of their own
  link_store $D/study_explorer/$split.zarr $F/$split.zarr
  [ -e $F/$split.json.gz ] || ln -s $D/study_explorer/$split.json.gz $F/$split.json.gz
done
for split in val test; do
  log "features explorer $split"
  $PY -m ignav.features data=study data.name=study_explorer_fusedpt $FUSED split=$split \
    hydra.run.dir=$O/features_explorer_$split > $O/features_explorer_$split.log 2>&1 ||
    { log "FAILED features $split"; exit 1; }
done
wait  # for the train collection
bash "$(dirname "$0")/data_noise.sh"
