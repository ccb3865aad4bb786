# Sourced by the ladder's scripts (experiments/ladder/*.sh). Every step skips itself when its
# result file exists, so a killed script is rerun as it is and goes on where it stopped.
: "${IGNAV_ROOT:?set IGNAV_ROOT to the data/outputs root (with the study data in it)}"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
O=$IGNAV_ROOT/outputs/ladder
# One copy of each script at a time: two would see the same result missing and compute it twice.
mkdir -p "$O"; exec 9> "$O/.lock-$(basename "$0" .sh)"
flock -n 9 || { echo "another $(basename "$0") is running (lock $O/.lock-$(basename "$0" .sh))"; exit 1; }
PY="nice -n 5 python"
D=$IGNAV_ROOT/data
TRAIN="data=study goal=image model=transformer_small datamodule.batch_size=32 logger=csv build_data=false trainer.max_epochs=20 trainer.enable_progress_bar=false"
EVAL="data=study logger=none num_threads=1 progress=false video.num_episodes=0"
FUSED="encoder=fused_cnn_gridhouse"
# The rows: each adds one change to the row above (README.md, "The rows", says why r5 branches off).
R0="data.name=study encoder=tiny"                                     # tiny, random weights, oracle data
R1="data.name=study_fusedpt $FUSED"                                   # + GridHouse-pretrained goal-fused CNN (frozen)
R2="data.name=study_explorer_fusedpt $FUSED"                          # + the exploring expert's data
R3="$R2 datamodule.context_length=32"                                 # + memory: T = 32
R4="data.name=study_xnoise_fusedpt $FUSED datamodule.context_length=32" # + expert noise 0.1 in the train split
log() { echo "$(date -u +%T) $*"; }
# link_store SRC.zarr DST.zarr: DST shares SRC's frames, episodes and goals (symlinks) and keeps its
# own features, so an encoder's features can be cached beside a read-only store
link_store() {
  mkdir -p "$2"
  for part in episodes episodes.json.gz frames goals; do [ -e "$2/$part" ] || ln -s "$1/$part" "$2/$part"; done
  [ -e "$2/zarr.json" ] || cp "$1/zarr.json" "$2/zarr.json"
}
# train ROW SEED OVERRIDES...: $O/ROW/sSEED/train
train() {
  local row=$1 seed=$2; shift 2; local dir=$O/$row/s$seed/train
  mkdir -p "$O/$row/s$seed"
  [ -f "$dir/test_accuracy.md" ] && return
  log "train $row s$seed"
  $PY -m ignav.train $TRAIN "$@" seed=$seed hydra.run.dir=$dir > $dir.log 2>&1 || log "FAILED train $row s$seed"
}
# evaluate ROW SEED SPLIT K [OVERRIDES...]: online on the study's SPLIT episodes (val16: the 192
# episodes of data_val.sh), into $O/ROW/sSEED/SPLIT_kK (SPLIT_kK$TAG when TAG is set)
evaluate() {
  local row=$1 seed=$2 split=$3 k=$4; shift 4; local dir=$O/$row/s$seed/${split}_k$k${TAG:-}
  local eps=$D/study/$split.json.gz; [ "$split" = val16 ] && eps=$D/study_val16/val.json.gz
  [ -f "$dir/results.md" ] && return
  log "evaluate $row s$seed $split k$k${TAG:-} $*"
  $PY -m ignav.evaluate $EVAL "$@" ckpt_path=$O/$row/s$seed/train eval.sampling.k=$k \
    episodes=$eps hydra.run.dir=$dir > $dir.log 2>&1 || log "FAILED evaluate $row s$seed $split k$k"
}
# best_tag ROW TAG...: of ROW's val16 runs (k = 2) under each TAG, the TAG with the highest
# Success, averaged over seeds 0-2 (the first TAG on a tie)
best_tag() {
  python - "$O/$1" "${@:2}" <<'PY'
import json, statistics, sys
def mean(tag):
    return statistics.mean(json.load(open(f"{sys.argv[1]}/s{s}/val16_k2{tag}/summary.json"))["agents"].popitem()[1][-1]["success"] for s in range(3))
print(max(sys.argv[2:], key=mean))
PY
}
# p7dagger SEED ROUNDS SCHEDULE LOG: row p7's oracle-relabelled DAgger run from $O/p7/sSEED/train into
# $O/p7dagger/sSEED/dagger (privileged_bump.sh; privileged_bump_more.sh extends the same runs),
# every round tested at k = 1, 2 on the test episodes; output to LOG
p7dagger() {
  local s=$1 rounds=$2 schedule=$3 out=$4
  $PY -m ignav.dagger data=study $R4 "model.inputs=[goal_pose,collided]" datamodule.batch_size=32 logger=csv trainer.enable_progress_bar=false \
    "dagger.expert={kind: oracle, noise: 0.0}" eval.sampling.k=2 dagger.round0_ckpt=$O/p7/s$s/train dagger.dir=$O/p7dagger/s$s/dagger \
    "dagger.beta.schedule=$schedule" dagger.rounds=$rounds dagger.num_scenes=16 dagger.episodes_per_category=1 \
    dagger.num_shards=2 dagger.workers=1 dagger.eval_episodes=$D/study/val.json.gz \
    datamodule.windows_per_trajectory=proportional dagger.epochs_per_round=2 seed=$s \
    dagger.test_rounds=all "dagger.test_ks=[1,2]" dagger.test_episodes=$D/study/test.json.gz \
    > $out 2>&1
}
