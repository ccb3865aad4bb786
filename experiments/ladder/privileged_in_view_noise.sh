#!/bin/bash
# How exact must a goal locator be? Row p4v's policies (privileged_in_view.sh) tested at k = 2 with
# a Gaussian error on the in-view goal's bearing at every step (`eval.bearing_noise_deg`; trained
# without noise), into $O/p4v/sSEED/test_k2_noiseDEG. One job per seed, side by side.
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
for s in 0 1; do
  (for deg in 10 20 35; do TAG=_noise$deg evaluate p4v $s test 2 $N eval.bearing_noise_deg=$deg; done) &
done; wait
log "done"
