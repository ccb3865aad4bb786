"""What recognising the goal view once would buy a stop: r4o's test runs with the three perfect stops
and its best camera-only stop, side by side (oracle_stop.sh, stop_detector_room.sh).

    python experiments/ladder/oracle_seen_table.py $IGNAV_ROOT/outputs/ladder experiments/ladder

Writes oracle_seen.{md,csv}: r4o's test_k2_roomdet0.35 (the sdroom24 detector at 0.35, camera only),
test_k2_oracleview (`eval.stop=oracle_view`), test_k2_oracleseen (`eval.stop=oracle_seen`) and
test_k2_oraclestop (`eval.stop=oracle`), each pooled over the seeds that have it (95% percentile
bootstrap CI over the episode results). A run that has not finished is left out, never filled in.
"""

from __future__ import annotations

import sys
from pathlib import Path

from locator_table import _seeds, _table  # experiments/ladder/locator_table.py

RULES = [
    ("the sdroom24 detector at 0.35 (camera only)", "detector", "test_k2_roomdet0.35"),
    ("perfect, facing the goal view (eval.stop=oracle_view)", "oracle_view", "test_k2_oracleview"),
    ("perfect, once the goal view was seen (eval.stop=oracle_seen)", "oracle_seen",
     "test_k2_oracleseen"),
    ("perfect, anywhere (eval.stop=oracle)", "oracle", "test_k2_oraclestop"),
]  # fmt: skip


def main(root: Path, out: Path) -> None:
    seeds = _seeds(root, "r4o")
    rows = [([label], {"rule": rule}, seeds, folder) for label, rule, folder in RULES]
    if not _table(out, "oracle_seen", ["STOP on (r4o, k = 2)"], rows):
        sys.exit(f"error: no finished r4o test run with these stops under {root}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: oracle_seen_table.py ROOT OUT")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
