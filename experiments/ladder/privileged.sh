#!/bin/bash
# Beside the ladder: the privileged upper bound on r4's recipe (the goal's pose in the agent's frame
# given as an input, `model.inputs=[goal_pose]`), seed 0, test k = 2 and k = 1 (run by paper.sh, last).
. "$(dirname "$0")/common.sh"
N="data.name=study_xnoise_fusedpt"
train p4 0 $R4 "model.inputs=[goal_pose]"
for k in 2 1; do evaluate p4 0 test $k $N; done
log "done"
