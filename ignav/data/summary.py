"""The dataset summary that ignav.collect writes beside each store (the paper's Table 1) and its plot.

`<stem>_summary.{json,md,png}`: per (path type, difficulty) the episode count, expert success
(attempted / succeeded, from the collection's counts), mean length and expert SPL; the action
histogram; and a histogram of episode lengths per difficulty (the paper's Figure 6).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ignav.data.store import TrajectoryStore
from ignav.io import atomic_file
from ignav.task import ACTION_NAMES, DIFFICULTIES, PATH_TYPES


def summarize_store(store: TrajectoryStore) -> dict:
    """Per-category counts and expert success (paper Table 1), lengths, action histogram."""
    ep = store.episodes
    attempts: dict[str, dict[str, int]] = {}
    for shard in store.shards:
        for cat, v in shard.attrs.get("expert_attempts", {}).items():
            a = attempts.setdefault(cat, {"attempted": 0, "succeeded": 0})
            a["attempted"] += v["attempted"]
            a["succeeded"] += v["succeeded"]
    per_cat = {}
    for p in PATH_TYPES:
        for d in DIFFICULTIES:
            mask = (ep["path_type"] == p) & (ep["difficulty"] == d)
            att = attempts.get(f"{p}/{d}", {"attempted": 0, "succeeded": 0})
            per_cat[f"{p}/{d}"] = {
                "episodes": int(mask.sum()),
                "expert_attempted": att["attempted"],
                "expert_succeeded": att["succeeded"],
                "expert_success": att["succeeded"] / att["attempted"] if att["attempted"] else None,
                "mean_length": float(ep["num_steps"][mask].mean()) if mask.any() else None,
                "mean_spl": float(ep["expert_spl"][mask].mean()) if mask.any() else None,
            }
    actions = np.zeros(len(ACTION_NAMES), np.int64)
    for start in range(0, store.num_frames, 65536):  # chunked: never the whole column at once
        part = store.read_frames("action", start, min(start + 65536, store.num_frames))
        actions += np.bincount(part.astype(np.int64), minlength=len(ACTION_NAMES))
    lengths = {d: ep["num_steps"][ep["difficulty"] == d].tolist() for d in DIFFICULTIES}
    total_att = sum(a["attempted"] for a in attempts.values())
    total_ok = sum(a["succeeded"] for a in attempts.values())
    return {
        "store": str(store.path),
        "episodes": store.num_episodes,
        "frames": store.num_frames,
        "scenes": len(np.unique(ep["scene_id"])),
        "expert_success": total_ok / total_att if total_att else None,
        "expert_failed_dropped": total_att - total_ok,
        "mean_episode_length": float(ep["num_steps"].mean()) if store.num_episodes else None,
        "categories": per_cat,
        "actions": {name: int(n) for name, n in zip(ACTION_NAMES, actions)},
        "lengths": lengths,
    }


def _fmt(v, pct: bool = False, spl: bool = False) -> str:
    if v is None:
        return "-"
    if pct:
        return f"{100 * v:.1f}%"
    if isinstance(v, float):
        return f"{v:.3f}" if spl else f"{v:.1f}"
    return str(v)


def summary_counts(summary: dict) -> str:
    """Episodes, frames, scenes, mean length and expert success of a store, in one sentence."""
    return (
        f"{summary['episodes']} episodes, {summary['frames']} frames, {summary['scenes']} scenes; "
        f"mean episode length {_fmt(summary['mean_episode_length'])} steps; expert success "
        f"{_fmt(summary['expert_success'], True)} ({summary['expert_failed_dropped']} failed "
        "episodes dropped)"
    )


def summary_markdown(summary: dict) -> str:
    """The summary as markdown tables."""
    lines = [
        f"# Expert trajectories: {summary['store']}",
        "",
        summary_counts(summary),
        "",
        "| path type | difficulty | episodes | expert success | mean length | expert SPL |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for cat, v in summary["categories"].items():
        p, d = cat.split("/")
        lines.append(
            f"| {p} | {d} | {v['episodes']} | {_fmt(v['expert_success'], True)} "
            f"({v['expert_succeeded']}/{v['expert_attempted']}) | {_fmt(v['mean_length'])} | "
            f"{_fmt(v['mean_spl'], spl=True)} |"
        )
    total = sum(summary["actions"].values()) or 1
    lines += ["", "| action | frames | share |", "| --- | ---: | ---: |"]
    for name, n in summary["actions"].items():
        lines.append(f"| {name} | {n} | {100 * n / total:.1f}% |")
    return "\n".join(lines) + "\n"


def _plot_lengths(summary: dict, path: Path) -> None:
    import matplotlib  # deferred: a slow import, needed only for the plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    lengths = summary["lengths"]
    longest = max((max(v) for v in lengths.values() if v), default=1)
    bins = np.arange(0, longest + 6, 5)
    for d, v in lengths.items():
        if v:
            ax.hist(v, bins=bins, alpha=0.5, label=f"{d} (n={len(v)})")
    ax.set_xlabel("episode length (steps)")
    ax.set_ylabel("episodes")
    ax.set_title("Expert episode lengths per difficulty")
    if any(lengths.values()):
        ax.legend()
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def write_summary(
    store: TrajectoryStore, stem: Path, echo: bool = True, verbose: bool = False
) -> dict:
    """Write `<stem>_summary.{json,md,png}` for a store; returns the summary. `echo` prints one
    line (what the store holds, where its tables are), `verbose` the tables themselves."""
    summary = summarize_store(store)
    base = stem.with_name(stem.name + "_summary")
    with atomic_file(base.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    text = summary_markdown(summary)
    with atomic_file(base.with_suffix(".md")) as tmp:
        tmp.write_text(text)
    _plot_lengths(summary, base.with_suffix(".png"))
    if echo and verbose:
        print(text, end="")
    elif echo:
        print(f"{store.path.name}: {summary_counts(summary)}; tables: {base.with_suffix('.md')}")
    return summary

