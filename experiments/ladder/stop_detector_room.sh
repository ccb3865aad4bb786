#!/bin/bash
# More views of the goal's own room for the stop detector: sd8000r's recipe with room = 24 views
# per goal (8 before), because 53 of its 60 premature stops on val16 were in the goal's room,
# most facing 120-180 degrees away from the goal heading (questions/look_around.md).
#   stop_detector_room.sh train [STEPS]  python -m ignav.stop_detector, 8000 steps (or STEPS: a
#                                        finished run raised to more steps goes on), into
#                                        $IGNAV_ROOT/outputs/stop_detector/sdroom24
#   stop_detector_room.sh val T...       r4o seed 0 on the val16 episodes at each threshold T,
#                                        two at a time (folders val16_k2_roomdet<T>). The 8000-step
#                                        folders were run while sdroom24 held those weights.
#   stop_detector_room.sh test T         both seeds on the 240 test episodes
#   stop_detector_room.sh scanval T P    val16 with scans where the policy's STOP prob reaches P
#                                        (folder val16_k2_roomdet<T>_scan<P>)
. "$(dirname "$0")/common.sh"
# Training goes on in sdroom24; each finished length is kept as sdroom24_s<STEPS>, which the
# rollouts read (V=<STEPS> picks one, 8000 by default; folders of another V carry _s<V>).
DET=$IGNAV_ROOT/outputs/stop_detector/sdroom24
V=${V:-8000}; R=_room; [ "$V" = 8000 ] || R=_room_s$V
N="data.name=study_xov eval.stop=detector eval.stop_detector.path=${DET}_s$V"
case "$1" in
  train)
    mkdir -p "$(dirname "$DET")"
    $PY -m ignav.stop_detector data=study detector.steps=${2:-8000} detector.pairs.room=24 \
      detector.name=sdroom24 detector.progress=false >> "$DET.log" 2>&1 || { log "FAILED train"; exit 1; }
    steps=$(python -c "import json; print(json.load(open('$DET/manifest.json'))['steps'])")
    mkdir -p "${DET}_s$steps" && cp "$DET/detector.pt" "$DET/manifest.json" "${DET}_s$steps/" ;;
  val)
    shift; i=0
    for t in "$@"; do
      TAG=${R}det$t evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=$t &
      i=$((i + 1)); [ $((i % 2)) = 0 ] && wait
    done; wait ;;
  test)
    for s in 0 1; do
      TAG=${R}det$2 evaluate r4o $s test 2 $N eval.stop_detector.threshold=$2 &
    done; wait ;;
  scanval)
    TAG=${R}det$2_scan$3 evaluate r4o 0 val16 2 $N eval.stop_detector.threshold=$2 \
      eval.stop_detector.scan_policy_prob=$3 ;;
  *) echo "usage: stop_detector_room.sh train [STEPS] | val T... | test T | scanval T P" >&2; exit 2 ;;
esac
log "done"
