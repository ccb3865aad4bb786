"""The report's figures (matplotlib, Agg): each function returns a Figure; `png_bytes` encodes it.

The same functions draw the HTML report and the W&B panels, so both show the same plots.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

from ignav.eval.tables import DIFFICULTIES, PATH_TYPES
from ignav.report.runs import Run, axis_label, overall, value_of

DIFF_COLORS = {"easy": "tab:green", "medium": "tab:orange", "hard": "tab:red"}
FAILURE_COLORS = {
    "success": "#2ca02c",
    "early_stop": "#d62728",  # runs written before the premature-stop bands
    "premature_stop_under_2m": "#ff9896",
    "premature_stop_2_5m": "#d62728",
    "premature_stop_over_5m": "#8b0000",
    "missed_stop": "#e377c2",
    "timeout": "#ff7f0e",
    "stuck": "#8c564b",
    "oscillation": "#9467bd",
    "other": "#7f7f7f",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain(text) -> str:
    """Text drawn as written: run paths, overrides and labels may hold `$` (an unresolved
    `${...}`), which matplotlib would otherwise parse as mathtext (and fail on)."""
    return str(text).replace("$", r"\$")


def png_bytes(fig, dpi: int = 90) -> bytes:
    """Encode a figure as PNG and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    _plt().close(fig)
    return buf.getvalue()


def window_figure(rows: Sequence[dict], title: str):
    """Per-window-index accuracy: one panel per path type, one line per difficulty (mean ± std)."""
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(1, len(PATH_TYPES), figsize=(9, 3.2), sharey=True)
    for ax, pt in zip(axes, PATH_TYPES):
        for diff in DIFFICULTIES:
            pts = sorted(
                (int(r["window_index"]), float(r["mean"]), float(r["std"]))
                for r in rows
                if r["path_type"] == pt and r["difficulty"] == diff
            )
            if not pts:
                continue
            x = [p[0] + 1 for p in pts]
            m = [100 * p[1] for p in pts]
            s = [0.0 if math.isnan(p[2]) else 100 * p[2] for p in pts]
            ax.plot(x, m, marker="o", ms=3, color=DIFF_COLORS.get(diff), label=diff)
            lo = [a - b for a, b in zip(m, s)]
            hi = [a + b for a, b in zip(m, s)]
            ax.fill_between(x, lo, hi, color=DIFF_COLORS.get(diff), alpha=0.15)
        ax.set_title(f"{pt} paths", fontsize=10)
        ax.set_xlabel("window index")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="lower left")
    axes[0].set_ylabel("accuracy (%), mean ± std")
    fig.suptitle(plain(title), fontsize=10)
    fig.tight_layout()
    return fig


def taxonomy_counts(rows: list[dict]) -> dict[str, int]:
    """Episode outcomes of an agent's overall row: successes, each failure mode, other failures."""
    o = overall(rows) or {}
    n = int(o.get("n") or 0)
    rate = float(o.get("success") or 0.0)
    counts = {"success": round(rate * n) if math.isfinite(rate) else 0}
    for key, value in o.items():
        if key.startswith("fail_"):
            counts[key.removeprefix("fail_")] = int(value)
    rest = n - sum(counts.values())
    if rest > 0:
        counts["other"] = rest
    return counts


def taxonomy_figure(bars: Sequence[tuple[str, dict[str, int]]], title: str = "Episode outcomes"):
    """Stacked horizontal bars: one per (run, agent), segments = success and failure modes (%)."""
    plt = _plt()
    modes: list[str] = []
    for _, counts in bars:
        modes += [m for m in counts if m not in modes]
    fig, ax = plt.subplots(figsize=(9, 0.45 * len(bars) + 1.4))
    labels = [plain(b[0]) for b in bars]
    left = [0.0] * len(bars)
    for m in modes:
        width = []
        for _, counts in bars:
            total = sum(counts.values()) or 1
            width.append(100 * counts.get(m, 0) / total)
        ax.barh(labels, width, left=left, label=plain(m), color=FAILURE_COLORS.get(m))
        left = [a + b for a, b in zip(left, width)]
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("episodes (%)")
    ax.legend(ncol=len(modes), fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    ax.set_title(plain(title), fontsize=10, pad=24)
    fig.tight_layout()
    return fig


def _xs(values):
    """Numeric x positions when every value is a number, else categorical positions + tick labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return list(values), None
    cats = list(dict.fromkeys(str(v) for v in values))
    return [cats.index(str(v)) for v in values], cats


def sweep_figure(runs: Sequence[Run], keys: Sequence[str], title: str):
    """Metrics against the swept value: online Success/SPL (95% CI bars) per agent, offline accuracy.

    The first key is the x axis; further swept keys split the lines.
    """
    plt = _plt()
    x_key, line_keys = keys[0], list(keys[1:])
    series: dict[str, dict[str, list]] = {}  # panel -> line label -> [(x, y, lo, hi)]
    for run in runs:
        split = ", ".join(f"{k}={value_of(run, k)}" for k in line_keys)
        if run.offline is not None:
            acc = next((r for r in run.offline if r["path_type"] == "all"), None)
            if acc is not None:
                label = split or "offline"
                xv = value_of(run, x_key)
                series.setdefault("offline accuracy (%)", {}).setdefault(label, []).append(
                    (xv, 100 * float(acc["accuracy"]), None, None)
                )
        for agent, rows in (run.online or {}).items():
            o = overall(rows)
            if o is None:
                continue
            label = agent + (f" ({split})" if split else "")
            xv = value_of(run, x_key, agent)
            for metric, panel in (("success", "Success (%)"), ("spl", "SPL (%)")):
                lo, hi = o.get(f"{metric}_ci_low"), o.get(f"{metric}_ci_high")
                series.setdefault(panel, {}).setdefault(label, []).append(
                    (xv, 100 * float(o[metric]),
                     None if lo is None else 100 * float(lo), None if hi is None else 100 * float(hi))
                )  # fmt: skip
    panels = [p for p in ("Success (%)", "SPL (%)", "offline accuracy (%)") if p in series]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.2), squeeze=False)
    all_x = [p[0] for s in series.values() for pts in s.values() for p in pts]
    _, cats = _xs(all_x)
    for ax, panel in zip(axes[0], panels):
        for label, pts in series[panel].items():
            pts = [p for p in pts if p[0] is not None]
            if not pts:
                continue
            pos = [cats.index(str(p[0])) for p in pts] if cats else [p[0] for p in pts]
            order = sorted(range(len(pts)), key=lambda i: pos[i])
            xs = [pos[i] for i in order]
            ys = [pts[i][1] for i in order]
            if pts[0][2] is not None:
                err = [
                    [max(0.0, pts[i][1] - pts[i][2]) for i in order],
                    [max(0.0, pts[i][3] - pts[i][1]) for i in order],
                ]
                ax.errorbar(xs, ys, yerr=err, marker="o", ms=4, capsize=3, label=plain(label))
            else:
                ax.plot(xs, ys, marker="o", ms=4, label=plain(label))
        tops = [(p[3] if p[3] is not None else p[1]) for pts in series[panel].values() for p in pts]
        top = max([t for t in tops if math.isfinite(t)], default=0.0)
        ax.set_ylim(0, max(5.0, 1.1 * top))  # rates: from 0, and room above the largest CI
        if cats:
            ax.set_xticks(range(len(cats)), [plain(c) for c in cats], rotation=30, fontsize=8)
        elif all(isinstance(x, int) for x in all_x if x is not None):
            from matplotlib.ticker import MaxNLocator

            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel(plain(axis_label(x_key) or x_key))
        ax.set_ylabel(panel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(plain(title), fontsize=10)
    fig.tight_layout()
    return fig
