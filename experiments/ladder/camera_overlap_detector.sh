#!/bin/bash
# Camera only, both halves: p4x reads its overlap bit from the overlap probe on its own features
# (camera_overlap_probe.sh) and STOPs on the learned stop detector (stop_detector.sh), at k = 2.
#   camera_overlap_detector.sh val     seed 0 on val16: the probe with its own STOP, and with the
#                                      detector at 0.5 (r4o's val choice); folders
#                                      val16_k2_probe, val16_k2_probe_det0.5
#   camera_overlap_detector.sh test    both seeds on test, the detector at 0.5
#                                      (folder test_k2_probe_det0.5)
. "$(dirname "$0")/common.sh"
P=$IGNAV_ROOT/outputs/probe/xov_overlap_s0
DET=$IGNAV_ROOT/outputs/stop_detector/sd8000r
N="data.name=study_xov eval.in_view_probe=$P"
S="eval.stop=detector eval.stop_detector.path=$DET eval.stop_detector.threshold=0.5"
case "$1" in
  val)
    TAG=_probe evaluate p4x 0 val16 2 $N &
    TAG=_probe_det0.5 evaluate p4x 0 val16 2 $N $S &
    wait ;;
  test)
    for s in 0 1; do TAG=_probe_det0.5 evaluate p4x $s test 2 $N $S & done; wait ;;
  *) echo "usage: camera_overlap_detector.sh val | test" >&2; exit 2 ;;
esac
log "done"
