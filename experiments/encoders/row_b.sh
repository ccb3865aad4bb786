#!/usr/bin/env bash
# Issue 10, rows (b) and (c): a GridHouse-pretrained encoder, frozen, on the study data: `tiny` (per
# image, row b) or, with ENCODER=fused_cnn, the goal-fused CNN (row c).
# Features go to a data folder of its own ($DATA: symlinks to the read-only study stores, its own
# features/), then train (transformer_small, 20 epochs), test offline, evaluate online at k=1, 2.
# Usage: ENC=<pretrain out_dir> RUN=<outputs dir> [ENCODER=fused_cnn DATA=study_fusedpt] \
#   bash experiments/encoders/row_b.sh
set -euo pipefail
: "${ENC:?pretrain out_dir}" "${RUN:?outputs dir}"
DATA=${DATA:-study_tinypt}
ENCO=("encoder=${ENCODER:-tiny}" encoder.pretrained=true "encoder.weights=$ENC")
python -m ignav.features data=study "data.name=$DATA" "${ENCO[@]}" hydra.run.dir="$RUN/features"
[ -f "$RUN/train/checkpoints/last.ckpt" ] || python -m ignav.train data=study "data.name=$DATA" \
  "${ENCO[@]}" goal=image model=transformer_small datamodule.batch_size=32 logger=csv build_data=false \
  trainer.max_epochs=20 hydra.run.dir="$RUN/train"
for k in 1 2; do
  python -m ignav.evaluate data=study "data.name=$DATA" ckpt_path="$RUN/train" eval.sampling.k=$k \
    episodes="$IGNAV_ROOT/data/study/test.json.gz" num_threads=1 logger=none progress=false \
    video.num_episodes=0 hydra.run.dir="$RUN/eval_k$k"
done
