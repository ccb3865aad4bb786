#!/bin/bash
# The camera-only stop with a look-around: r4o with the stop detector sd8000r at its val choice
# (threshold 0.5, stop_detector.sh) also turns a full circle in place, reading the detector at
# every heading, where its own STOP probability reaches P or the detector's reaches Q without
# firing (eval.stop_detector.scan_*, ignav.eval.scan); k = 2.
#   stop_scan.sh val             r4o seed 0 on the val16 episodes: P = 0.05, 0.1, 0.2 and
#                                Q = 0.1, 0.25 alone (folders val16_k2_scan<P>_<Q>, 0 = off)
#   stop_scan.sh val2 P Q C      one more val16 run, cooldown C (folder val16_k2_scan<P>_<Q>_c<C>)
#   stop_scan.sh test P Q [C]    both seeds on the 240 test episodes with the val choice
#   stop_scan.sh oracle          privileged, an upper bound for the trigger: scan wherever a STOP
#                                would succeed (eval.stop_detector.scan_oracle=true), the detector
#                                still deciding; val16 with sd8000r at 0.5 (folder
#                                val16_k2_scanoracle) and sdroom24_s8000 at 0.35
#                                (val16_k2_roomdet0.35_scanoracle)
#   stop_scan.sh oracle_test     the same bound for sdroom24_s8000 at 0.35, both seeds, test
. "$(dirname "$0")/common.sh"
DET=$IGNAV_ROOT/outputs/stop_detector/sd8000r
N="data.name=study_xov eval.stop=detector eval.stop_detector.path=$DET eval.stop_detector.threshold=0.5"
ROOM="data.name=study_xov eval.stop=detector eval.stop_detector.threshold=0.35"
ROOM="$ROOM eval.stop_detector.path=$IGNAV_ROOT/outputs/stop_detector/sdroom24_s8000"
scan() {  # scan SEED SPLIT P Q C
  local c=${5:-8} tag=_scan$3_$4; [ "$c" = 8 ] || tag=${tag}_c$c
  TAG=$tag evaluate r4o "$1" "$2" 2 $N eval.stop_detector.scan_policy_prob=$3 \
    eval.stop_detector.scan_detector_prob=$4 eval.stop_detector.scan_cooldown=$c
}
case "$1" in
  val)
    scan 0 val16 0.05 0 & scan 0 val16 0.1 0 & wait
    scan 0 val16 0.2 0 & scan 0 val16 0 0.1 & wait
    scan 0 val16 0 0.25 ;;
  val2) scan 0 val16 "$2" "$3" "$4" ;;
  test)
    [ -n "$3" ] || { echo "usage: stop_scan.sh test P Q [C]" >&2; exit 2; }
    scan 0 test "$2" "$3" "$4" & scan 1 test "$2" "$3" "$4" & wait ;;
  oracle)
    TAG=_scanoracle evaluate r4o 0 val16 2 $N eval.stop_detector.scan_oracle=true &
    TAG=_roomdet0.35_scanoracle evaluate r4o 0 val16 2 $ROOM eval.stop_detector.scan_oracle=true &
    wait ;;
  oracle_test)
    for s in 0 1; do
      TAG=_roomdet0.35_scanoracle evaluate r4o $s test 2 $ROOM eval.stop_detector.scan_oracle=true &
    done; wait ;;
  *) echo "usage: stop_scan.sh val | val2 P Q C | test P Q [C] | oracle | oracle_test" >&2; exit 2 ;;
esac
log "done"
