#!/bin/bash
# Row r4's data: the exploring expert with a random non-STOP action at 10% of its steps (it re-plans
# from where the action left it; the recorded target is always the expert's own action), train split
# only; val and test are the clean explorer stores (offline accuracy stays comparable with r2/r3).
# Then the shipped fused encoder's features for it, as for study_explorer_fusedpt.
. "$(dirname "$0")/common.sh"
N=$D/study_xnoise
mkdir -p $O
if [ ! -f $N/train_summary.json ]; then
  log "collect train (explorer, noise 0.1)"
  $PY -m ignav.collect data=study data.name=study_xnoise data.expert.kind=explorer data.expert.noise=0.1 \
    split=train workers=1 progress=false > $O/collect_xnoise.log 2>&1 || { log "FAILED collect"; exit 1; }
fi
[ "$1" = collect ] && exit 0  # `data_noise.sh collect`: the collection only (data_fresh.sh runs it beside)
F=$D/study_xnoise_fusedpt
link_store $N/train.zarr $F/train.zarr  # the frames are shared, the features are its own
for split in val test; do  # the clean explorer stores, with their features
  [ -e $F/$split.zarr ] || ln -s $D/study_explorer_fusedpt/$split.zarr $F/$split.zarr
  [ -e $F/$split.json.gz ] || ln -s $D/study_explorer_fusedpt/$split.json.gz $F/$split.json.gz
done
[ -e $F/train.json.gz ] || ln -s $N/train.json.gz $F/train.json.gz
log "features"
$PY -m ignav.features data=study data.name=study_xnoise_fusedpt $FUSED hydra.run.dir=$O/features_xnoise > $O/features_xnoise.log 2>&1 || log "FAILED features"
log "done"
