#!/bin/bash
# A camera-only stop: the camera-only r4o stops once its own STOP probability reaches p
# (`eval.stop=prob eval.stop_prob=p`; otherwise top-k among the moves), at k = 2.
#   stop_prob.sh val     seed 0 on the 192 val16 episodes: the paper's `sample` rule and p in
#                        0.05, 0.1, 0.2, 0.35 (folders val16_k2_sample, val16_k2_prob<p>)
#   stop_prob.sh test P  both seeds on the 240 test episodes with the val choice P
#                        (folder test_k2_prob<P>)
. "$(dirname "$0")/common.sh"
N="data.name=study_xov"
case "$1" in
  val)
    TAG=_sample evaluate r4o 0 val16 2 $N eval.stop=sample &
    for p in 0.05 0.1 0.2 0.35; do
      TAG=_prob$p evaluate r4o 0 val16 2 $N eval.stop=prob eval.stop_prob=$p &
      [ $p = 0.1 ] && wait
    done; wait ;;
  test)
    [ -n "$2" ] || { echo "usage: stop_prob.sh test P" >&2; exit 2; }
    for s in 0 1; do TAG=_prob$2 evaluate r4o $s test 2 $N eval.stop=prob eval.stop_prob=$2 & done; wait ;;
  *) echo "usage: stop_prob.sh val | test P" >&2; exit 2 ;;
esac
log "done"
