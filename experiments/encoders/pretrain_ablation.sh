#!/usr/bin/env bash
# Short pretraining runs (issue 10, step 1): one `python -m ignav.pretrain` per recipe, into
# $OUT/<name>; experiments/encoders/pretrain_table.py then tabulates their manifests.
# Usage: STEPS=400 OUT=/work/shared_root/outputs/pretrain/ablation bash pretrain_ablation.sh NAME...
set -euo pipefail
STEPS=${STEPS:-400}
OUT=${OUT:-outputs/pretrain/ablation}
common=(pretrain.progress=false "pretrain.steps=$STEPS" "pretrain.ckpt_every=$STEPS" logger=none)
for name in "$@"; do
  case $name in
    base56) extra=() ;;                                   # the shipped recipe (56 px, grid2)
    base126) extra=(+experiment=pretrain_tiny128) ;;      # the study's encoder size (126 px)
    grid3_126) extra=(+experiment=pretrain_tiny128 encoder.recipe.pool=grid3) ;;
    lr2_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=2e-3 pretrain.encoder_lr=1e-3) ;;
    lrhalf_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=5e-4 pretrain.encoder_lr=2.5e-4) ;;
    lr4_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=4e-3 pretrain.encoder_lr=2e-3) ;;
    vis50_lr2_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=2e-3 pretrain.encoder_lr=1e-3
      pretrain.visible_share=0.5) ;;
    headonly_126) extra=(+experiment=pretrain_tiny128 pretrain.freeze_encoder=true) ;;  # random, frozen
    fresh_lr2_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=2e-3 pretrain.encoder_lr=1e-3
      pretrain.refresh_every=40) ;;                       # 10x the scenes: one new bank per 10 steps
    fresh8_lr2_126) extra=(+experiment=pretrain_tiny128 pretrain.lr=2e-3 pretrain.encoder_lr=1e-3
      pretrain.slots=8 pretrain.refresh_every=40) ;;      # 8 banks at once, one new per 5 steps
    *) extra=(${EXTRA:?unknown recipe $name: give its overrides in EXTRA}) ;;
  esac
  [ -f "$OUT/$name/manifest.json" ] && continue
  echo "== $name: ${extra[*]}"
  python -m ignav.pretrain "${common[@]}" "${extra[@]}" "pretrain.out_dir=$OUT/$name"
done
