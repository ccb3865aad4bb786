"""The tracking study's table: each recipe's seeds pooled, Success with its 95% bootstrap CI, by
path type, SPL and the failure taxonomy.

    python experiments/tracking/table.py OUT_PREFIX LABEL=RUN[,RUN...] [LABEL=RUN[,RUN...] ...]

Each LABEL names one row; its RUNs (`ignav.evaluate` folders, one per training seed) are pooled
episode by episode (`ignav.results.pool_seeds`). Writes OUT_PREFIX.md and OUT_PREFIX.csv.
"""

from __future__ import annotations

import csv
import sys
from collections import Counter
from pathlib import Path

from ignav.results import pool_seeds, pooled

FAILURES = ("premature_stop_under_2m", "premature_stop_2_5m", "premature_stop_over_5m",
            "missed_stop", "stuck", "timeout")  # fmt: skip


def row(label: str, runs: list[str]) -> dict:
    records = pool_seeds(runs)
    s, lo, hi = pooled(records, "success")
    fails = Counter(r.get("failure") for r in records if not r["success"])
    out = {
        "recipe": label,
        "seeds": len(runs),
        "episodes": len(records),
        "success": 100 * s,
        "ci_low": 100 * lo,
        "ci_high": 100 * hi,
        "straight": 100 * pooled(records, "success", "straight")[0],
        "curved": 100 * pooled(records, "success", "curved")[0],
        "spl": 100 * pooled(records, "spl")[0],
    }
    out.update({f: fails.get(f, 0) for f in FAILURES})
    return out


def main() -> None:
    if len(sys.argv) < 3 or any("=" not in a for a in sys.argv[2:]):
        sys.exit(__doc__)
    out = Path(sys.argv[1])
    rows = []
    for arg in sys.argv[2:]:
        label, runs = arg.rsplit("=", 1)  # a label may hold "=", a run folder does not
        rows.append(row(label, runs.split(",")))
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    head = ["recipe", "seeds", "episodes", "Success [95% CI]", "straight / curved", "SPL"]
    lines = ["| " + " | ".join(head + list(FAILURES)) + " |", "|" + "---|" * (len(head) + 6)]
    for r in rows:
        cells = [
            r["recipe"], str(r["seeds"]), str(r["episodes"]),
            f"{r['success']:.1f} [{r['ci_low']:.1f}, {r['ci_high']:.1f}]",
            f"{r['straight']:.1f} / {r['curved']:.1f}", f"{r['spl']:.1f}",
        ] + [str(r[f]) for f in FAILURES]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
