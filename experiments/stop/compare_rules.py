"""One table of stop rules from evaluate run directories, on the episodes every run holds.

    python experiments/stop/compare_rules.py OUT.md LABEL=RUN_DIR [LABEL=RUN_DIR ...]

Reads each run's episodes (ignav.results.episodes), keeps the episode ids common to
all runs, and reports per rule: Success and SPL with 95% bootstrap CIs (ignav.eval.metrics
.bootstrap_ci, 1000 resamples, seed 0, as evaluate prints them), and the premature-stop (any
band of PREMATURE_STOP_MODES) and missed-stop rates with their CIs, from the taxonomy evaluate
recorded per episode. Also writes OUT.csv beside OUT.md.
"""

import csv
import sys
from pathlib import Path

from ignav.eval.metrics import PREMATURE_STOP_MODES, bootstrap_ci
from ignav.results import episodes


def pct(r, k):
    return f"{100 * r[k]:.1f} [{100 * r[k + '_ci_low']:.1f}, {100 * r[k + '_ci_high']:.1f}]"


def main(out: Path, runs: dict[str, str]) -> None:
    records = {label: {r["episode_id"]: r for r in episodes(d)} for label, d in runs.items()}
    common = sorted(set.intersection(*(set(r) for r in records.values())))
    rows = []
    for label, recs in records.items():
        eps = [recs[i] for i in common]
        values = {
            "success": [r["success"] for r in eps],
            "spl": [r["spl"] for r in eps],
            "premature_stop": [float(r["failure"] in PREMATURE_STOP_MODES) for r in eps],
            "missed_stop": [float(r["failure"] == "missed_stop") for r in eps],
            "timeout": [float(r["failure"] in ("timeout", "stuck", "oscillation")) for r in eps],
        }
        row = {"rule": label, "episodes": len(eps)}
        for k, v in values.items():
            lo, hi = bootstrap_ci(v)
            row[k], row[f"{k}_ci_low"], row[f"{k}_ci_high"] = sum(v) / len(v), lo, hi
        row["steps"] = sum(r["episode_length"] for r in eps) / len(eps)
        for m in PREMATURE_STOP_MODES:  # the premature stops per distance band (% of episodes)
            row[m] = sum(r["failure"] == m for r in eps) / len(eps)
        rows.append(row)

    cols = ("success", "spl", "premature_stop", "missed_stop", "timeout")
    lines = [
        "| rule | episodes | Succ % | SPL % | premature stop % | missed stop % | timeout/stuck % | steps/ep | "
        + " | ".join(m.replace("premature_stop_", "prem. ") + " %" for m in PREMATURE_STOP_MODES)
        + " |",
        "|---|---:|---|---|---|---|---|---:|" + "---:|" * len(PREMATURE_STOP_MODES),
    ]
    for r in rows:
        cells = [pct(r, k) for k in cols]
        bands = " | ".join(f"{100 * r[m]:.1f}" for m in PREMATURE_STOP_MODES)
        lines.append(
            f"| {r['rule']} | {r['episodes']} | "
            + " | ".join(cells)
            + f" | {r['steps']:.1f} | {bands} |"
        )
    out.write_text("\n".join(lines) + "\n")
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(out.read_text())


if __name__ == "__main__":
    main(Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:]))
