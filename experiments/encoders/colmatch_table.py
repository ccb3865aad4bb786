"""The column-correspondence probe's held-out figures, one row per (run, evaluated step).

    python experiments/encoders/colmatch_table.py OUT.md RUN=FILE.jsonl ...

A line without a step (an `eval` of saved weights) shows "–" there.
"""

import json
import sys
from pathlib import Path

from ignav.errors import IgnavError, exit_on_error
from ignav.io import atomic_file

COLUMNS = (
    ("step", "step", "{}"),
    ("wall_s", "wall s", "{:.0f}"),
    ("ce", "match loss (train)", "{:.2f}"),
    ("where_acc_seen_pm1", "match ±1 col, seen columns", "{:.3f}"),
    ("where_acc_seen_twin_pm1", "match ±1 col, twins", "{:.3f}"),
    ("depth_abs_err_m", "depth err. (m)", "{:.2f}"),
    ("visible_with_matches", "in-view pairs with ≥ 2 matches", "{:.2f}"),
    ("bearing_err_visible_deg", "bearing err., in view (°)", "{:.1f}"),
    ("bearing_err_visible_sharing_deg", "bearing err., in view and sharing (°)", "{:.1f}"),
)


def cell(row: dict, key: str, fmt: str) -> str:
    return "–" if row.get(key) is None else fmt.format(row[key])


def main() -> None:
    bad = [a for a in sys.argv[2:] if "=" not in a or not Path(a.split("=", 1)[1]).is_file()]
    if len(sys.argv) < 3 or bad:
        raise IgnavError(
            f"usage: colmatch_table.py OUT.md RUN=FILE.jsonl ... (not a RUN=FILE: {bad})"
        )
    out, runs = Path(sys.argv[1]), [a.split("=", 1) for a in sys.argv[2:]]
    lines = [
        "# Column-correspondence probe: held-out figures (8 val-split scenes, 10,112 pairs, 723 in view)",
        "",
        "| run | " + " | ".join(title for _, title, _ in COLUMNS) + " |",
        "|---" * (len(COLUMNS) + 1) + "|",
    ]
    floor = None  # the geometry's floor: from the newest row that has all of its figures
    for name, path in runs:
        for line in Path(path).read_text().splitlines():
            row = json.loads(line)
            if floor is None or "gt_geometry_err_visible_sharing_deg" in row:
                floor = row
            lines.append(f"| {name} | " + " | ".join(cell(row, k, f) for k, _, f in COLUMNS) + " |")
    lines += [
        "",
        f'Always "straight ahead": {floor["ahead_err_visible_deg"]:.1f}° on the in-view pairs'
        + (
            f", {floor['ahead_err_visible_sharing_deg']:.1f}° on those sharing ≥ 2 columns"
            if "ahead_err_visible_sharing_deg" in floor
            else ""
        )
        + ". "
        f"The same geometry with the simulator's matches and depths: "
        f"{floor['gt_geometry_err_visible_deg']:.1f}° on the in-view pairs"
        + (
            f", {floor['gt_geometry_err_visible_sharing_deg']:.1f}° on the "
            f"{floor['visible_sharing_pairs']} of them that share ≥ 2 columns with the goal view"
            if "gt_geometry_err_visible_sharing_deg" in floor
            else ""
        )
        + ". Chance for a ±1-column match is about 3 / 32.",
        "",
    ]
    with atomic_file(out) as tmp:
        tmp.write_text("\n".join(lines))


if __name__ == "__main__":
    with exit_on_error():
        main()
