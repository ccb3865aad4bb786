#!/bin/bash
# Hard negatives from the goal image's look-alike places: sdroom24's recipe (room = 24 views per
# goal) plus, per goal, the 16 grid views at least 2 m away whose colours are closest to the goal
# image's (`detector.pairs.lookalike=16`), because ignav.analysis.lookalike finds such places for most
# goals that face a wall up close, where the detector stops early (questions/lookalike.md).
#   stop_detector_lookalike.sh train        python -m ignav.stop_detector, 8000 steps, into
#                                           $IGNAV_ROOT/outputs/stop_detector/sdlook16
#   stop_detector_lookalike.sh val T...     r4o seed 0 on the val16 episodes at each threshold T,
#                                           two at a time (folders val16_k2_lookdet<T>)
#   stop_detector_lookalike.sh test T [S]   seeds S (default "0 1") on the 240 test episodes
. "$(dirname "$0")/common.sh"
DET=$IGNAV_ROOT/outputs/stop_detector/sdlook16
N="data.name=study_xov eval.stop=detector eval.stop_detector.path=$DET"
case "$1" in
  train)
    mkdir -p "$(dirname "$DET")"
    $PY -m ignav.stop_detector data=study detector.steps=8000 detector.pairs.room=24 \
      detector.pairs.lookalike=16 detector.name=sdlook16 detector.progress=false \
      >> "$DET.log" 2>&1 || { log "FAILED train"; exit 1; } ;;
  val)
    shift; i=0
    for t in "$@"; do
      TAG=_lookdet$t evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=$t &
      i=$((i + 1)); [ $((i % 2)) = 0 ] && wait
    done; wait ;;
  test)
    for s in ${3:-0 1}; do
      TAG=_lookdet$2 evaluate r4o $s test 2 $N eval.stop_detector.threshold=$2 &
    done; wait ;;
  *) echo "usage: stop_detector_lookalike.sh train | val T... | test T [SEEDS]" >&2; exit 2 ;;
esac
log "done"
