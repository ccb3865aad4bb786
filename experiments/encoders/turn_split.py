"""The goal-in-view turn split of trained policies (ignav.analysis.turn_split) on a split of a dataset.

    python experiments/encoders/turn_split.py <data dir> <split> <out.md> NAME=<run dir or .ckpt> ...

Each NAME=<checkpoint> gets two tables (all goal-in-view expert-turn frames; only the turn onsets) (the run directory resolves to the checkpoint its offline test
used); the tables go to <out.md> and a CSV beside it (<out>.csv, one row per policy and bin; its
`name` column is NAME, `policy` the share where the policy's turn equals the expert's). CSVs written
before `name` existed lost NAME to that share in a column both called `policy`.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from ignav.analysis.turn_split import policy_turn_split, turn_split_markdown
from ignav.data.datamodule import TrajectoryDataModule
from ignav.eval.checkpoints import load_checkpoint


def main(data_dir: str, split: str, out: str, *runs: str) -> None:
    md, table = [], []
    for spec in runs:
        name, ckpt = spec.split("=", 1)
        _, module = load_checkpoint(ckpt, "cpu")
        dm = TrajectoryDataModule(
            data_dir,
            module.encoder.key,
            context_length=int(module.context_length),
            inputs=list(module.inputs or []),  # a policy's per-step inputs (e.g. goal_pose_in_view)
        )
        for onsets in (False, True):
            rows = policy_turn_split(module, dm, split, onsets=onsets)
            frames = "turn onsets (previous action not a turn)" if onsets else "all frames"
            title = f"{name}: {frames} ({split}, {module.encoder.key})"
            md.append(turn_split_markdown(rows, title))
            table += [
                {"name": name, "encoder_key": module.encoder.key, "onsets": onsets, **r}
                for r in rows
            ]
            print(md[-1], flush=True)
    Path(out).write_text("\n".join(md))
    with open(Path(out).with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)


if __name__ == "__main__":
    main(*sys.argv[1:])
