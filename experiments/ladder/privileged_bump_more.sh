#!/bin/bash
# The privileged bound's oracle DAgger (privileged_bump.sh) was still rising at its last round
# (round 3, fixed in advance). This extends the same runs to 5 rounds (β 0 for rounds 4 and 5; the
# saved rounds are kept, as a rerun with more rounds does), tests the new rounds at k = 1, 2, and
# the round to report is then the best one on val averaged over the seeds (dagger_table.py).
. "$(dirname "$0")/common.sh"
for s in ${SEEDS:-0 1 2}; do
  dir=$O/p7dagger/s$s/dagger
  [ -f $dir/rounds/r005/test_k1/results.md ] && continue
  log "dagger p7 s$s, rounds 4-5"
  p7dagger $s 5 "[0.5,0.25,0,0,0]" $O/p7dagger/s$s/dagger_more.log || log "FAILED dagger p7 s$s rounds 4-5"
done
log "done"
