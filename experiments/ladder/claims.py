"""The paper's claims re-tested on the ladder's best recipe (paper.sh's runs): tables and figures.

    python experiments/ladder/claims.py $IGNAV_ROOT/outputs/ladder experiments/ladder

Writes claims_table2.md (Table 2's layout: Success / SPL per path type x difficulty, Transformer vs
BC-GRU at k = 2, pooled over three training seeds), claims_k_sweep.md (k = 1-4), claims_context.md
(T = 2, 4, 8, 16, 32, seed 0, k = 2), claims_table3.md (offline accuracy per category, Table 3's
layout), copies of the per-window accuracy plots of both models and of the data's episode-length
histograms (Figure 6). Pooling and CIs as table.py.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
from table import _ci, episodes, offline, pooled  # experiments/ladder/table.py

from ignav.errors import IgnavError
from ignav.eval.metrics import PREMATURE_STOP_MODES
from ignav.results import offline_results

CATS = [(p, d) for p in ("straight", "curved") for d in ("easy", "medium", "hard")]
MODELS = [("Transformer (r3)", "r3"), ("BC-GRU", "gru")]


def seed_dirs(root: Path, row: str) -> list[Path]:
    return sorted(p for p in (root / row).glob("s*") if p.is_dir())


def online_eps(root: Path, row: str, k: int, seeds: list[str] | None = None) -> list[dict]:
    eps = []
    for p in seed_dirs(root, row):
        if seeds is None or p.name in seeds:
            eps += episodes(p / f"test_k{k}") or []
    return eps


def table2(root: Path) -> str:
    head = " | ".join(f"{p} {d} Succ | SPL" for p, d in CATS)
    lines = [f"| model | seeds | {head} | overall Succ [95% CI] |", "|---" * 15 + "|"]
    for label, row in MODELS:
        eps = online_eps(root, row, 2)
        if not eps:
            lines.append(f"| {label} | 0 |" + " – |" * 13)
            continue
        cells = []
        for p, d in CATS:
            sub = [e for e in eps if e["path_type"] == p and e["difficulty"] == d]
            cells += [
                f"{100 * np.mean([e['success'] for e in sub]):.1f}",
                f"{100 * np.mean([e['spl'] for e in sub]):.1f}",
            ]
        n = sum(1 for p in seed_dirs(root, row) if episodes(p / "test_k2"))
        lines.append(
            f"| {label} | {n} | " + " | ".join(cells) + f" | {_ci(pooled(eps, 'success'))} |"
        )
    return "\n".join(lines)


def table3(root: Path) -> str:
    lines = ["| model | seeds | " + " | ".join(f"{p} {d}" for p, d in CATS) + " | all |"]
    lines.append("|---" * 9 + "|")
    for label, row in MODELS:
        accs = []
        for p in seed_dirs(root, row):
            try:
                rows = offline_results(p / "train")
            except IgnavError:  # not finished yet
                continue
            accs.append({(r["path_type"], r["difficulty"]): float(r["accuracy"]) for r in rows})
        if not accs:
            continue
        keys = [*CATS, ("all", "all")]
        vals = [f"{100 * np.mean([a[c] for a in accs]):.1f}" for c in keys]
        lines.append(f"| {label} | {len(accs)} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def k_sweep(root: Path) -> str:
    lines = ["| model | k | seeds | Success [95% CI] | SPL [95% CI] | premature stops | missed stop "
             "| stuck | oscillation | timeout |", "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for label, row in MODELS:
        for k in (1, 2, 3, 4):
            per_seed = [p for p in seed_dirs(root, row) if episodes(p / f"test_k{k}")]
            eps = online_eps(root, row, k)
            if not eps:
                continue
            f = {x: sum(e["failure"] == x for e in eps) for x in
                 ("missed_stop", "stuck", "oscillation", "timeout")}  # fmt: skip
            early = sum(e["failure"] in PREMATURE_STOP_MODES for e in eps)
            lines.append(
                f"| {label} | {k} | {len(per_seed)} | {_ci(pooled(eps, 'success'))} "
                f"| {_ci(pooled(eps, 'spl'))} | {early} | {f['missed_stop']} | {f['stuck']} "
                f"| {f['oscillation']} | {f['timeout']} |"
            )
    return "\n".join(lines)


def context(root: Path) -> str:
    lines = ["| T | run | test acc | STOP recall | Success [95% CI] (k = 2, seed 0) | SPL |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for t, row in ((2, "ctx2"), (4, "ctx4"), (8, "r2"), (16, "ctx16"), (32, "r3")):
        run = root / row / "s0"
        off = offline(run / "train")
        eps = episodes(run / "test_k2")
        if off is None and eps is None:
            lines.append(f"| {t} | {row} | not run | | | |")
            continue
        acc = f"{100 * off['acc']:.1f}" if off else "–"
        rec = f"{off['stop_r']:.2f}" if off else "–"
        succ = _ci(pooled(eps, "success")) if eps else "not run"
        spl = _ci(pooled(eps, "spl")) if eps else "–"
        lines.append(f"| {t} | {row} | {acc} | {rec} | {succ} | {spl} |")
    return "\n".join(lines)


def main(root: Path, out: Path) -> None:
    parts = {
        "claims_table2.md": table2(root),
        "claims_table3.md": table3(root),
        "claims_k_sweep.md": k_sweep(root),
        "claims_context.md": context(root),
    }
    for name, text in parts.items():
        (out / name).write_text(text + "\n")
        print(f"## {name}\n{text}\n")
    for label, row in (("transformer", "r3"), ("gru", "gru")):
        src = root / row / "s0" / "train" / "test_window_accuracy.png"
        if src.exists():
            shutil.copyfile(src, out / f"claims_window_accuracy_{label}.png")
            shutil.copyfile(src.with_suffix(".csv"), out / f"claims_window_accuracy_{label}.csv")
    # Figure 6 (episode lengths) of the best recipe's data: the exploring expert's study stores,
    # as ignav.collect drew them ($IGNAV_ROOT/data/study_explorer/<split>_summary.png).
    data = root.parent.parent / "data" / "study_explorer"
    for split in ("train", "test"):
        if (data / f"{split}_summary.png").exists():
            shutil.copyfile(
                data / f"{split}_summary.png", out / f"claims_episode_lengths_{split}.png"
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
