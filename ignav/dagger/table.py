"""The per-round DAgger table (CSV + Markdown) and its plot, from the rounds' `round.json` rows."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from ignav.io import atomic_file

# (column, header, kind): kind "pct" is a rate shown in %, "int" a count, "f" a number.
COLUMNS = (
    ("round", "round", "int"),
    ("beta", "β", "f"),
    ("episodes", "episodes", "int"),
    ("frames", "new frames", "int"),
    ("collided_frames", "collided frames (new)", "int"),
    ("total_frames", "total frames", "int"),
    ("expert_share", "expert-acted steps", "pct"),
    ("agree_rollout", "policy = label on its rollout (before training)", "pct"),
    ("label_fit", "label fit (round's labels after training)", "pct"),
    ("acc_expert_val", "offline acc., val expert states", "pct"),
    ("agree_visited_val", "agreement, val learner-visited states", "pct"),
    ("val_success", "val Succ", "pct"),
    ("val_success_ci_low", "Succ CI low", "pct"),
    ("val_success_ci_high", "Succ CI high", "pct"),
    ("val_spl", "val SPL", "pct"),
    ("val_episodes", "val episodes", "int"),
    ("early_stop", "early stop", "int"),
    ("missed_stop", "missed stop", "int"),
    ("stuck", "stuck", "int"),
    ("oscillation", "oscillation", "int"),
    ("timeout", "timeout", "int"),
    ("rollout_s", "rollout s", "f"),
    ("features_s", "features s", "f"),
    ("train_s", "train s", "f"),
    ("eval_s", "eval s", "f"),
    ("round_s", "round s", "f"),
)


def read_rows(rounds_dir: Path) -> list[dict]:
    """Every finished round's row, in round order."""
    rows = []
    for p in sorted(Path(rounds_dir).glob("r*/round.json")):
        rows.append(json.loads(p.read_text()))
    return sorted(rows, key=lambda r: r["round"])


def _cell(value, kind: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if kind == "pct":
        return f"{100 * value:.1f}"
    if kind == "int":
        return str(int(value))
    return f"{value:.3g}" if abs(value) < 10 else f"{value:.0f}"


ROUNDS_NOTE = (
    "Rates in %. Round 0 is the expert store; round r's data are rollouts of round r-1's "
    "policy with the expert acting with probability β. *policy = label on its rollout*: the "
    "rolling policy's arg-max against the expert's labels on the states it visited, before "
    "training on them; *label fit*: the round's policy on the labels of its own round; "
    "*agreement, val learner-visited states* beside *offline acc., val expert states*: their "
    "gap is the covariate shift. Failure counts are over the val episodes."
)


def failure_counts(overall: dict) -> dict[str, int]:
    """The tables' failure columns from an overall results row (its `fail_<mode>` counts)."""
    from ignav.eval.metrics import PREMATURE_STOP_MODES

    counts = {"early_stop": int(sum(overall.get(f"fail_{m}", 0) for m in PREMATURE_STOP_MODES))}
    for mode in ("missed_stop", "stuck", "oscillation", "timeout"):
        counts[mode] = overall.get(f"fail_{mode}", 0)
    return counts


def markdown(
    rows: list[dict], columns=COLUMNS, title: str = "DAgger rounds", note=ROUNDS_NOTE
) -> str:
    head = [h for _, h, _ in columns]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(c), k) for c, _, k in columns) + " |")
    return "\n".join([*lines, "", note]) + "\n"


def _write_csv_md(csv_path: Path, md_path: Path, rows: list[dict], columns, **md) -> None:
    """One table as CSV (raw values) and Markdown (formatted cells), each written atomically."""
    with atomic_file(csv_path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[c for c, _, _ in columns], extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c) for c, _, _ in columns})
    with atomic_file(md_path) as tmp:
        tmp.write_text(markdown(rows, columns, **md))


def write_table(root: Path, rows: list[dict]) -> dict[str, Path]:
    """dagger_rounds.csv, .md and .png in the run folder."""
    root = Path(root)
    files = {"csv": root / "dagger_rounds.csv", "md": root / "dagger_rounds.md"}
    _write_csv_md(files["csv"], files["md"], rows, COLUMNS)
    if rows:
        files["png"] = plot(rows, root / "dagger_rounds.png")
    return files


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    return path


def plot(rows: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["round"] for r in rows]

    def series(key):
        return [float("nan") if r.get(key) is None else 100 * r[key] for r in rows]

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(x, series("val_success"), "o-", label="val Succ")
    lo, hi = series("val_success_ci_low"), series("val_success_ci_high")
    ax.fill_between(x, lo, hi, alpha=0.2)
    ax.plot(x, series("val_spl"), "s-", label="val SPL")
    ax.set(title="online, val split", xlabel="round", ylabel="%")
    ax.legend()
    ax = axes[1]
    for key, label in (
        ("acc_expert_val", "offline acc. (val expert states)"),
        ("agree_visited_val", "agreement (val learner-visited)"),
        ("label_fit", "label fit (own round)"),
        ("agree_rollout", "agreement before training (train rollouts)"),
    ):
        ax.plot(x, series(key), "o-", label=label)
    ax.set(title="labels", xlabel="round", ylabel="%", ylim=(0, 100))
    ax.legend(fontsize=7)
    ax = axes[2]
    bottom = [0.0] * len(rows)
    for key in ("early_stop", "missed_stop", "stuck", "oscillation", "timeout"):
        vals = [float(r.get(key) or 0) for r in rows]
        ax.bar(x, vals, bottom=bottom, label=key.replace("_", " "))
        bottom = [b + v for b, v in zip(bottom, vals, strict=True)]
    ax.set(title="val failures", xlabel="round", ylabel="episodes")
    ax.legend(fontsize=7)
    for a in axes:
        a.set_xticks(x)
    return _save(fig, path)


# ---------------------------------------------------------------------------- test table
# (column, header, kind) of dagger_test_rounds.{csv,md}: one row per (round, k), from the test
# summaries of ignav.dagger.loop (`dagger.test_rounds`).
TEST_COLUMNS = (
    ("round", "round", "int"),
    ("k", "k", "int"),
    ("n", "episodes", "int"),
    ("success", "Succ", "pct"),
    ("success_ci_low", "Succ CI low", "pct"),
    ("success_ci_high", "Succ CI high", "pct"),
    ("spl", "SPL", "pct"),
    ("spl_ci_low", "SPL CI low", "pct"),
    ("spl_ci_high", "SPL CI high", "pct"),
    ("early_stop", "early stop", "int"),
    ("missed_stop", "missed stop", "int"),
    ("stuck", "stuck", "int"),
    ("oscillation", "oscillation", "int"),
    ("timeout", "timeout", "int"),
)


TEST_NOTE = (
    "Rates in %, 95% bootstrap CIs. Each round's policy (round 0: the expert store's) rolled "
    "out on the test episodes with top-k sampling at each k (ignav.evaluate's rollouts); "
    "failure counts are episodes. Settings are chosen on val (dagger_rounds.md); this table is "
    "for the final report."
)


def write_test_table(root: Path, summaries: list[dict]) -> dict[str, Path]:
    """dagger_test_rounds.csv, .md and .png in the run folder: every tested round at every k."""
    root = Path(root)
    rows = sorted(
        ({**s, **failure_counts(s)} for s in summaries), key=lambda r: (r["k"], r["round"])
    )
    files = {"test_csv": root / "dagger_test_rounds.csv", "test_md": root / "dagger_test_rounds.md"}
    _write_csv_md(
        files["test_csv"], files["test_md"], rows, TEST_COLUMNS,
        title="DAgger rounds on the test episodes", note=TEST_NOTE,
    )  # fmt: skip
    if rows:
        files["test_png"] = plot_test(rows, root / "dagger_test_rounds.png")
    return files


def plot_test(rows: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for k in sorted({r["k"] for r in rows}):
        mine = [r for r in rows if r["k"] == k]
        x = [r["round"] for r in mine]
        axes[0].plot(x, [100 * r["success"] for r in mine], "o-", label=f"Succ, k = {k}")
        axes[0].fill_between(
            x,
            [100 * r["success_ci_low"] for r in mine],
            [100 * r["success_ci_high"] for r in mine],
            alpha=0.2,
        )
        axes[0].plot(x, [100 * r["spl"] for r in mine], "s--", label=f"SPL, k = {k}")
        axes[1].plot(x, [r["stuck"] + r["oscillation"] for r in mine], "o-", label=f"k = {k}")
    axes[0].set(title="online, test split", xlabel="round", ylabel="%")
    axes[1].set(title="stuck + oscillation (test)", xlabel="round", ylabel="episodes")
    for a in axes:
        a.set_xticks(sorted({r["round"] for r in rows}))
        a.legend(fontsize=7)
    return _save(fig, path)
