#!/bin/bash
# The correlated extreme of privileged_in_view_noise.sh: the same p4v policies at k = 2 with one
# Gaussian bearing error per episode (a constant bias, `eval.bearing_noise_kind=episode`), into
# $O/p4v/sSEED/test_k2_biasDEG. One job per seed, side by side.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do
  (for deg in 10 20 35; do
    TAG=_bias$deg evaluate p4v $s test 2 $N eval.bearing_noise_deg=$deg eval.bearing_noise_kind=episode
  done) &
done; wait
log "done"
