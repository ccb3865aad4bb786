#!/bin/bash
# The paper's claims re-tested on the best recipe that the ladder had when this ran: row r3 (the
# shipped goal-fused encoder, frozen; the exploring expert's data; T = 32), chosen over r2 on the
# 192-episode val split (README.md, "How to read every number here"). Rows are "$O/<name>/s<seed>" like the ladder's.
#   gru:   the BC-GRU on the same data and windows, test k = 2 and k = 1; seed 0 first (a 4.1 M
#          parameter GRU at T = 32 trains for about 20 min here), seeds 1, 2 last, as time allows
#   ctxT:  the Transformer at T = 2, 4, 16 (T = 8 is r2, T = 32 is r3), seed 0, test k = 2
#   k sweep: r3 at k = 3 and 4 (seed 0; seeds 1, 2 last, as time allows; k = 1, 2 are the ladder's)
# Then dagger_r5.sh (r5's seeds 1 and 2), then the rest of the k sweep and the privileged bound.
. "$(dirname "$0")/common.sh"
while pgrep -f "experiments/ladder/rows.sh" > /dev/null; do sleep 20; done
while pgrep -f "hydra.run.dir=$O/gru/s0/train" > /dev/null; do sleep 20; done  # left by an earlier copy
X="data.name=study_explorer_fusedpt"
G="$R3 model=gru model.optimizer.lr=5e-4"
train gru 0 $G; evaluate gru 0 test 2 $X
for T in 2 4 16; do train ctx$T 0 $R2 datamodule.context_length=$T; done
for T in 2 4 16; do evaluate ctx$T 0 test 2 $X; done
for k in 3 4; do evaluate r3 0 test $k $X; done
evaluate gru 0 test 1 $X
bash experiments/ladder/dagger_r5.sh
for s in 1 2; do for k in 3 4; do evaluate r3 $s test $k $X; done; done
for s in 1 2; do train gru $s $G; evaluate gru $s test 2 $X; done
bash experiments/ladder/privileged.sh
log "done"
