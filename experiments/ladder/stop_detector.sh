#!/bin/bash
# A learned camera-only stop: the camera-only r4o (its navigation untouched) STOPs where the stop
# detector says its view is inside the goal's STOP region (`eval.stop=detector`), at k = 2.
#   stop_detector.sh train      python -m ignav.stop_detector, 8000 steps, into
#                               $IGNAV_ROOT/outputs/stop_detector/sd8000r
#   stop_detector.sh val        r4o seed 0 on the 192 val16 episodes, thresholds 0.5, 0.7, 0.9
#                               (folders val16_k2_det<t>)
#   stop_detector.sh val2       the same for threshold 0.35, and 0.35 and 0.5 with n = 2
#                               consecutive steps (folders val16_k2_det0.35, val16_k2_det2x<t>)
#   stop_detector.sh test T [N] both seeds on the 240 test episodes with the val choice T
#                               (folder test_k2_det<T>, or test_k2_det<N>x<T> with N steps)
. "$(dirname "$0")/common.sh"
DET=$IGNAV_ROOT/outputs/stop_detector/sd8000r
N="data.name=study_xov eval.stop=detector eval.stop_detector.path=$DET"
case "$1" in
  train)
    [ -f "$DET/detector.pt" ] || $PY -m ignav.stop_detector data=study detector.steps=8000 \
      detector.name=sd8000r detector.progress=false > "$DET.log" 2>&1 || log "FAILED train" ;;
  val)
    for t in 0.5 0.7 0.9; do
      TAG=_det$t evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=$t &
      [ $t = 0.7 ] && wait
    done; wait ;;
  val2)
    TAG=_det0.35 evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=0.35 &
    TAG=_det2x0.35 evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=0.35 eval.stop_detector.n=2 &
    wait
    TAG=_det2x0.5 evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=0.5 eval.stop_detector.n=2 ;;
  test)
    [ -n "$2" ] || { echo "usage: stop_detector.sh test T [N]" >&2; exit 2; }
    n=${3:-1}; tag=_det$2; [ "$n" = 1 ] || tag=_det${n}x$2
    for s in 0 1; do
      TAG=$tag evaluate r4o $s test 2 $N eval.stop_detector.threshold=$2 eval.stop_detector.n=$n &
    done; wait ;;
  *) echo "usage: stop_detector.sh train | val | val2 | test T [N]" >&2; exit 2 ;;
esac
log "done"
