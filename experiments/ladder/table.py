"""The ladder's tables and bar plot from its run folders ($IGNAV_ROOT/outputs/ladder/<row>/s<seed>/).

    python experiments/ladder/table.py $IGNAV_ROOT/outputs/ladder experiments/ladder
    python experiments/ladder/table.py $IGNAV_ROOT/outputs/ladder experiments/ladder NAME ROW...

Writes ladder.md, ladder.csv and ladder.png; with NAME and ROWs, NAME.{md,csv,png} of those rows
only (rows run later, on another machine, without the ladder's other run folders).

Per row: offline test accuracy and STOP recall / precision (mean over seeds, from each run's
test_accuracy.csv and test_confusion.csv, or the test_confusion.md of older runs); online Success,
SPL and SoftSPL at k = 2 and k = 1 on the study's 240 test episodes, pooled over the row's seeds
(the mean over all seed x episode results, with a 95% percentile bootstrap CI over those results;
the per-seed successes beside it show the seed spread, which that CI does not include); success on
straight and on curved episodes against the row's expert; the failure taxonomy summed over seeds.
A row or seed that has not run yet is shown as missing, never filled in.
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np

from ignav.errors import IgnavError
from ignav.eval.metrics import FAILURE_MODES
from ignav.results import episodes as run_episodes
from ignav.results import offline_results, pooled

# (row, what it adds, the expert whose labels it learns from)
ROWS = [
    ("r0", "`tiny` encoder, random weights, oracle data (the paper's layout)", "oracle"),
    ("r1", "+ goal-fused CNN, GridHouse-pretrained (`fused_cnn_gridhouse`), frozen", "oracle"),
    ("r2", "+ the exploring expert's data instead of the oracle's", "explorer"),
    ("r3", "+ memory: context T = 32 instead of 8", "explorer"),
    ("r4", "+ expert noise 0.1 in the training data", "explorer"),
    ("r5", "r2 + 3 DAgger rounds relabelled by the explorer (a branch from r2)", "explorer"),
    ("r6", "r4 + the goal-distance head, stop rule chosen on val", "explorer"),
    ("r7", "+ the `collided` input (bump sensor)", "explorer"),
    # beside the ladder
    ("gru", "beside: the BC-GRU on r3's recipe (same data, T = 32)", "explorer"),
    ("p4", "beside: r4 + the goal's pose given (privileged upper bound)", "explorer"),
]
# beside the ladder, tabled on their own (`table.py ROOT OUT NAME ROW...`)
EXTRA_ROWS = [
    (
        "p4v",
        "beside: r4 + the goal's pose only while it is in view (the in-view bound)",
        "explorer",
    ),
    ("p4b", "beside: r4 + only the goal's bearing while it is in view (no distance)", "explorer"),
    ("p4i", "beside: r4 + only whether the goal is in view (no bearing)", "explorer"),
    ("p4o", "beside: r4 + only whether the goal image's content is in view", "explorer"),
    ("r4o", "beside: r4's recipe on the overlap explorer's data (camera only)", "explorer_overlap"),
    ("p4x", "beside: r4o + whether the goal image's content is in view", "explorer_overlap"),
]
# Expert success on the same 240 test episodes (experiments/explorer/explorer_on_test.md,
# oracle_on_test.md, overlap_explorer_on_test.md): (straight, curved, all).
EXPERT = {
    "oracle": (1.0, 1.0, 1.0),
    "explorer": (119 / 120, 115 / 120, 234 / 240),
    "explorer_overlap": (119 / 120, 116 / 120, 235 / 240),  # overlap_explorer_on_test.md
}


def offline(train: Path) -> dict | None:
    """Test accuracy and STOP recall/precision of one training run (None if it has not finished)."""
    try:
        total = next(r for r in offline_results(train) if r["path_type"] == "all")
    except IgnavError:  # not finished yet
        return None
    if (conf := train / "test_confusion.csv").exists():
        with conf.open() as f:
            stop = {r[0]: float(r[1]) for r in csv.reader(f) if r[0].startswith("stop_")}
        p, r = stop["stop_precision"], stop["stop_recall"]
    else:  # runs from before test_confusion.csv: the Markdown's one-decimal percentages
        text = (train / "test_confusion.md").read_text()
        m = re.search(r"STOP precision ([\d.]+)%, recall ([\d.]+)%", text)
        p, r = float(m[1]) / 100, float(m[2]) / 100
    return {"acc": float(total["accuracy"]), "stop_p": p, "stop_r": r}


def episodes(run: Path) -> list[dict] | None:
    """The evaluate run's episode records (ignav.results), None while it has not finished."""
    try:
        return run_episodes(run)
    except IgnavError:
        return None


def row_figures(root: Path, row: str) -> dict:
    seeds = sorted(p for p in (root / row).glob("s*") if p.is_dir())
    out: dict = {"seeds": [p.name for p in seeds], "offline": [], "online": {}}
    for p in seeds:
        if (o := offline(p / "train")) is not None:
            out["offline"].append(o)
    for k in (2, 1):
        if (o := online_figures(seeds, f"test_k{k}")) is not None:
            out["online"][k] = o
    return out


def online_figures(seeds: list[Path], folder: str) -> dict | None:
    """The online test `folder` of each seed's run, pooled (None if no seed has finished it)."""
    per_seed, eps_all = [], []
    for p in seeds:
        eps = episodes(p / folder)
        if eps is None:
            continue
        per_seed.append((p.name, float(np.mean([e["success"] for e in eps]))))
        eps_all += eps
    if not eps_all:
        return None
    return {
        "per_seed": per_seed,
        "n": len(eps_all),
        **{m: pooled(eps_all, m) for m in ("success", "spl", "soft_spl")},
        "straight": pooled(eps_all, "success", "straight"),
        "curved": pooled(eps_all, "success", "curved"),
        "fails": {f: sum(e["failure"] == f for e in eps_all) for f in FAILURE_MODES},
    }


def _ci(t: tuple[float, float, float]) -> str:
    return f"{100 * t[0]:.1f} [{100 * t[1]:.1f}, {100 * t[2]:.1f}]"


def main(root: Path, out: Path, name: str = "ladder", only: list[str] | None = None) -> None:
    rows = ROWS + EXTRA_ROWS if only else ROWS
    unknown = sorted(set(only or []) - {r for r, _, _ in rows})
    if unknown:
        sys.exit(f"error: unknown rows {unknown}; choose from {[r for r, _, _ in rows]}")
    rows = [r for r in rows if only is None or r[0] in only]
    figs = {row: row_figures(root, row) for row, _, _ in rows}
    lines = [
        "| row | change | seeds | test acc | STOP recall / precision | k = 2 Success [95% CI] "
        "| per seed | SPL | SoftSPL | straight (of expert) | curved (of expert) | k = 1 Success "
        "| k = 2 failures (summed over seeds) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    records = []
    for row, change, expert in rows:
        f = figs[row]
        off = f["offline"]
        acc = f"{100 * np.mean([o['acc'] for o in off]):.1f}" if off else "–"
        stop = (
            f"{np.mean([o['stop_r'] for o in off]):.2f} / {np.mean([o['stop_p'] for o in off]):.2f}"
            if off
            else "–"
        )
        k2, k1 = f["online"].get(2), f["online"].get(1)
        ex = EXPERT[expert]
        if k2:
            seeds = ", ".join(f"{100 * s:.1f}" for _, s in k2["per_seed"])
            st, cu = k2["straight"], k2["curved"]
            straight = f"{_ci(st)} ({100 * st[0] / ex[0]:.0f}%)"
            curved = f"{_ci(cu)} ({100 * cu[0] / ex[1]:.0f}%)"
            fails = ", ".join(f"{n} {c}" for n, c in k2["fails"].items() if c)
            cells = [
                _ci(k2["success"]),
                seeds,
                _ci(k2["spl"]),
                _ci(k2["soft_spl"]),
                straight,
                curved,
            ]
        else:
            cells, fails = ["not run"] + ["–"] * 5, "–"
        k1s = f"{_ci(k1['success'])} ({len(k1['per_seed'])} seeds)" if k1 else "not run"
        n_seeds = max(len(off), len(k2["per_seed"]) if k2 else 0)
        lines.append(
            f"| {row} | {change} | {n_seeds} | {acc} | {stop} | "
            + " | ".join(cells)
            + f" | {k1s} | {fails} |"
        )
        for k, o in f["online"].items():
            records.append(
                {"row": row, "k": k, "n": o["n"], "seeds": len(o["per_seed"]),
                 "success": o["success"][0], "success_ci_low": o["success"][1],
                 "success_ci_high": o["success"][2], "spl": o["spl"][0],
                 "soft_spl": o["soft_spl"][0], "straight": o["straight"][0],
                 "curved": o["curved"][0], "expert": expert,
                 "test_acc": np.mean([x["acc"] for x in off]) if off else float("nan"),
                 "stop_recall": np.mean([x["stop_r"] for x in off]) if off else float("nan"),
                 **{f"fail_{n}": c for n, c in o["fails"].items()}}
            )  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    if records:
        with (out / f"{name}.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(records[0]))
            w.writeheader()
            w.writerows(records)
    plot(figs, out / f"{name}.png")
    print("\n".join(lines))


def plot(figs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(figs)
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for j, (k, color) in enumerate(((2, "tab:blue"), (1, "tab:gray"))):
        xs, ys, err = [], [], [[], []]
        for i, r in enumerate(rows):
            o = figs[r]["online"].get(k)
            if o is None:
                continue
            m, lo, hi = (100 * v for v in o["success"])
            xs.append(i + (j - 0.5) * 0.38)
            ys.append(m)
            err[0].append(m - lo)
            err[1].append(hi - m)
        ax.bar(xs, ys, width=0.36, yerr=err, capsize=3, color=color, label=f"k = {k}")
    ax.set_xticks(range(len(rows)), rows)
    ax.set_ylabel("test success (%)")
    ax.set_title(
        f"{'The ladder' if path.stem == 'ladder' else path.stem}: success on 240 unseen-scene "
        "test episodes, pooled over seeds (95% CI)"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: table.py ROOT OUT [NAME ROW...]")
    if len(sys.argv) == 4:
        sys.exit("error: name the rows after NAME: table.py ROOT OUT NAME ROW...")
    main(Path(sys.argv[1]), Path(sys.argv[2]), *(sys.argv[3:4] or ["ladder"]), sys.argv[4:] or None)
