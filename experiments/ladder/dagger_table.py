"""Issue 12's per-round table: every DAgger run's rounds on the study's 240 test episodes, k = 1, 2.

    python experiments/ladder/dagger_table.py $IGNAV_ROOT/outputs experiments/ladder

Reads each run's `rounds/rNNN/round.json` (β, frames, label fit, val success, wall time) and
`rounds/rNNN/test_kK/` (written by `dagger.test_rounds=all`, `dagger_tests.sh`; read as the ladder's
tables read a test folder), and writes
dagger_test_rounds.{md,csv,png}. A run with several training seeds (r5) is pooled over its seeds
per round: the mean over all seed x episode results with a 95% percentile bootstrap CI over those
results (per-seed values beside it; that CI leaves out the seed spread). A round or k that has not
been tested is shown as missing, never filled in.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
from table import episodes, pooled  # experiments/ladder/table.py

from ignav.dagger.table import read_rows
from ignav.eval.metrics import PREMATURE_STOP_MODES

# (name, encoder, labelling expert, learner k in the rollouts, T, round size, seed run folders)
RUNS = [
    ("tiny + oracle", "`tiny`, random", "oracle", 2, 8, 96, ["ladder/d_tiny_oracle/s0/dagger"]),
    ("tiny + explorer", "`tiny`, random", "explorer", 1, 32, 96, ["xdagger/run"]),
    ("fused + oracle", "fused, GridHouse-pretrained", "oracle", 2, 8, 96, ["cdagger/run"]),
    (
        "fused + explorer (r5)",
        "fused, GridHouse-pretrained",
        "explorer",
        2,
        8,
        96,
        ["rowc/xdagger", "ladder/r5/s1/dagger", "ladder/r5/s2/dagger"],
    ),
    (
        "privileged p7 + oracle",
        "fused, GridHouse-pretrained; + goal pose, bump sensor",
        "oracle",
        2,
        32,
        96,
        ["ladder/p7dagger/s0/dagger", "ladder/p7dagger/s1/dagger", "ladder/p7dagger/s2/dagger"],
    ),
    (
        "fused + explorer, 6x rounds",
        "fused, GridHouse-pretrained",
        "explorer",
        2,
        8,
        576,
        ["ladder/r5big/s0/dagger"],
    ),
]
KS = (2, 1)
STUCKISH = ("stuck", "oscillation")


def figures(root: Path) -> list[dict]:
    """One record per (run, round, k) with pooled test figures (None where not tested)."""
    records = []
    for name, encoder, expert, learner_k, context, size, folders in RUNS:
        runs = [root / f for f in folders]
        rounds = [{row["round"]: row for row in read_rows(r / "rounds")} for r in runs]
        for r in sorted(set().union(*[set(x) for x in rounds])):
            meta = [x[r] for x in rounds if r in x]
            for k in KS:
                per_seed, eps = [], []
                for run in runs:
                    e = episodes(run / f"rounds/r{r:03d}/test_k{k}")
                    if e is not None:
                        per_seed.append(float(np.mean([x["success"] for x in e])))
                        eps += e
                rec = {
                    "run": name, "encoder": encoder, "expert": expert, "learner_k": learner_k,
                    "T": context, "round_episodes": size, "round": r, "k": k,
                    "beta": meta[0]["beta"], "seeds": len(meta), "tested_seeds": len(per_seed),
                    "label_fit": float(np.mean([m["label_fit"] for m in meta])),
                    "val_success": float(np.mean([m["val_success"] for m in meta])),
                    "round_s": float(np.mean([m["round_s"] for m in meta])),
                    "new_frames": int(np.mean([m["frames"] for m in meta])) if r else None,
                }  # fmt: skip
                if eps:
                    success, lo, hi = pooled(eps, "success")
                    fails = [x["failure"] for x in eps]
                    rec.update(
                        n=len(eps),
                        success=success,
                        ci_low=lo,
                        ci_high=hi,
                        per_seed=per_seed,
                        spl=float(np.mean([x["spl"] for x in eps])),
                        early_stop=sum(f in PREMATURE_STOP_MODES for f in fails),
                        missed_stop=fails.count("missed_stop"),
                        stuck_osc=sum(f in STUCKISH for f in fails),
                        timeout=fails.count("timeout"),
                    )
                records.append(rec)
    return records


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def markdown(records: list[dict]) -> str:
    lines = [
        "| run | round | β | k | test Succ [95% CI] | per seed | SPL | early stop | missed stop "
        "| stuck + osc. | timeout | label fit | val Succ (k of the run) | round s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for rec in records:
        if "n" in rec:
            succ = f"{_pct(rec['success'])} [{_pct(rec['ci_low'])}, {_pct(rec['ci_high'])}]"
            cells = [
                succ,
                ", ".join(_pct(s) for s in rec["per_seed"]),
                _pct(rec["spl"]),
                *(str(rec[c]) for c in ("early_stop", "missed_stop", "stuck_osc", "timeout")),
            ]
        else:
            cells = ["not tested"] + ["–"] * 6
        lines.append(
            f"| {rec['run']} | {rec['round']} | {rec['beta']:.3g} | {rec['k']} | "
            + " | ".join(cells)
            + f" | {_pct(rec['label_fit'])} | {_pct(rec['val_success'])} | {rec['round_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def summary(records: list[dict]) -> str:
    """One line per run: test success and stuck + oscillation per round, at each k."""
    lines = [
        "| run | encoder | labels | seeds | k = 2 Succ, round 0 → last | k = 1 Succ, round 0 → last "
        "| stuck + osc. k = 2 / k = 1, round 0 → last | label fit, last round | wall s / round |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, encoder, expert, *_ in RUNS:
        mine = [r for r in records if r["run"] == name]
        if not mine:
            continue

        def at(k, key, fmt=_pct, mine=mine):
            rows = sorted((r for r in mine if r["k"] == k), key=lambda r: r["round"])
            return " → ".join(fmt(r[key]) if key in r else "–" for r in rows)

        def ends(k, mine=mine):
            rows = sorted((r for r in mine if r["k"] == k and "n" in r), key=lambda r: r["round"])
            return f"{rows[0]['stuck_osc']} → {rows[-1]['stuck_osc']}" if rows else "–"

        last = max(r["round"] for r in mine)
        walls = [r["round_s"] for r in mine if r["round"] > 0 and r["k"] == KS[0]]
        seeds = max(r["tested_seeds"] for r in mine)
        fit = next(r["label_fit"] for r in mine if r["round"] == last)
        lines.append(
            f"| {name} | {encoder} | {expert} | {seeds} | {at(2, 'success')} | "
            f"{at(1, 'success')} | {ends(2)} / {ends(1)} | {_pct(fit)} | "
            f"{', '.join(f'{w:.0f}' for w in walls)} |"
        )
    return "\n".join(lines) + "\n"


def plot(records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, k in zip(axes, KS, strict=True):
        for name, *_ in RUNS:
            mine = [r for r in records if r["run"] == name and r["k"] == k and "n" in r]
            if not mine:
                continue
            x = [r["round"] for r in mine]
            y = np.array([100 * r["success"] for r in mine])
            err = [y - [100 * r["ci_low"] for r in mine], [100 * r["ci_high"] for r in mine] - y]
            ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=name)
        ax.set(title=f"test Success per DAgger round, k = {k}", xlabel="round", ylabel="%")
        ax.set_xticks(range(1 + max(r["round"] for r in records)))
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(root: Path, out: Path) -> None:
    records = figures(root)
    (out / "dagger_test_rounds.md").write_text(
        "Test Success (%) per DAgger round, 240 test episodes (pooled over seeds where several):\n\n"
        + summary(records)
        + "\nEvery round in full (Succ, SPL in %; failures are episodes, summed over seeds):\n\n"
        + markdown(records)
    )
    keys = [k for k in records[0] if k != "per_seed"] + ["n", "success", "ci_low", "ci_high",
            "per_seed", "spl", "early_stop", "missed_stop", "stuck_osc", "timeout"]  # fmt: skip
    keys = list(dict.fromkeys(keys))
    with open(out / "dagger_test_rounds.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for rec in records:
            w.writerow({k: rec.get(k) for k in keys})
    plot(records, out / "dagger_test_rounds.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
