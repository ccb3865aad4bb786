"""Tabulate the held-out metrics of finished pretrainings (their manifest.json files).

    python experiments/encoders/pretrain_table.py <out.md> <pretrain dir> ...

Each <pretrain dir> is a `python -m ignav.pretrain` out_dir; <out.md> gets one Markdown row per
directory and <out>.csv the same numbers.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

COLUMNS = (
    ("bearing_err_visible_deg", "bearing err, goal in view (deg)", "{:.1f}"),
    ("bearing_err_visible_median_deg", "median (deg)", "{:.1f}"),
    ("bearing_err_deg", "bearing err, all (deg)", "{:.1f}"),
    ("stop_f1", "STOP F1", "{:.3f}"),
    ("visible_f1", "in-view F1", "{:.3f}"),
    ("geodesic_median_err_m", "geodesic median err (m)", "{:.2f}"),
    ("retrieval_top1", "retrieval top-1", "{:.3f}"),
)


def row(path: Path) -> dict:
    m = json.loads((path / "manifest.json").read_text())
    h = m["heldout_metrics"]
    secs = m.get("seconds_this_run", {})
    return {
        "name": path.name,
        "image_size": m["image_size"],
        "pool": m["encoder"]["recipe"]["pool"],
        "steps": m["steps"],
        "train_s": round(float(secs.get("train", float("nan")))),
        **{k: h[k] for k, _, _ in COLUMNS},
        "command": m["command"],
    }


def main(out: str, *dirs: str) -> None:
    rows = [row(Path(d)) for d in dirs if (Path(d) / "manifest.json").is_file()]
    head = ["recipe", "px", "pool", "steps", "train s (wall)", *(t for _, t, _ in COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["name"], r["image_size"], r["pool"], r["steps"], r["train_s"]]
        cells += [f.format(r[k]) for k, _, f in COLUMNS]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    Path(out).write_text("\n".join(lines) + "\n")
    with open(Path(out).with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:])
