#!/bin/bash
# never_stop.sh SPLIT (val16 or test): r4o seed 0 walking on without ever stopping (STOP only once
# its STOP probability reaches 0.9999999), folder SPLIT_k2_neverstop. Until a stop rule's first
# STOP its rollout is this one, so tracking_stop.py replays any rule along these trajectories.
. "$(dirname "$0")/common.sh"
TAG=_neverstop evaluate r4o 0 $1 2 data.name=study_xov eval.stop=prob eval.stop_prob=0.9999999
log "done"
