"""Pictures of evaluated episodes (a video of each picked episode and its final-path PNG) and of a
sweep's stop failures against the swept setting."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from ignav.eval.video import save_path_figure, write_video
from ignav.sim.topdown import draw_topdown


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def write_pictures(out: Path, per_agent: Mapping[str, list], picked, make_env, video) -> dict:
    """Videos and final-path PNGs (agent path beside the shortest path) of the picked episodes."""
    wanted = set(picked)
    env = make_env()
    written: dict[str, list[str]] = {"videos": [], "paths": []}
    for label, results in per_agent.items():
        for r in results:
            if r.episode_id not in wanted:
                continue
            name = _safe(f"{label}_{r.episode_id}")
            if r.frames:
                p = write_video(
                    out / "videos" / name,
                    r.frames,
                    int(video.get("fps", 8)),
                    video.get("format", "gif"),
                )
                written["videos"].append(str(p))
            if video.get("path_png", True):
                env.reset(options={"episode": r.episode})
                ep = r.episode
                common = {
                    "start": (*ep.start_position, ep.start_heading),
                    "goal": (*ep.goal_position, ep.goal_heading),
                }
                # The geodesic polyline from the start, on the env's distance field to this goal.
                shortest = env.field.shortest_path(tuple(ep.start_position))
                mine = draw_topdown(env.scene, path=r.path, **common)
                best = draw_topdown(env.scene, shortest_path=shortest, **common)
                title = (
                    f"{label} {r.episode_id} ({r.path_type}/{r.difficulty}): success {r.success:.0f}, "
                    f"SPL {r.spl:.2f}, {r.episode_length} steps, geodesic {r.geodesic_distance:.2f} m"
                )
                p = save_path_figure(out / "paths" / f"{name}.png", mine, best, title, label)
                written["paths"].append(str(p))
    return written


def plot_stop_sweep(
    path: Path, rows: list[dict], key: str, values: list[float], groups: list[str] | None = None
) -> Path:
    """Premature-stop, missed-stop and Success rates (%) of sweep rows against a swept number.

    One line per metric (colour) and per group of the other swept settings and agent (line style).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = groups or [""] * len(rows)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    curves = (
        ("premature_stop", "premature stop", "tab:red"),
        ("missed_stop", "missed stop", "tab:purple"),
        ("success", "Success", "tab:green"),
    )
    styles = ("-", "--", ":", "-.")
    lines = list(dict.fromkeys((g, r["agent"]) for g, r in zip(groups, rows)))
    for i, (group, agent) in enumerate(lines):
        pts = sorted(
            (v, r) for v, g, r in zip(values, groups, rows) if g == group and r["agent"] == agent
        )
        xs = [v for v, _ in pts]
        tag = " ".join(t for t in (group, agent if len({a for _, a in lines}) > 1 else "") if t)
        for metric, name, color in curves:
            ax.plot(
                xs, [100 * r[metric] for _, r in pts], marker="o", color=color,
                ls=styles[i % len(styles)], label=f"{name} {tag}".strip(),
            )  # fmt: skip
    ax.set_xlabel(key)
    ax.set_ylabel("% of episodes")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Stop failures and Success against " + key.split(".")[-1])
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
    return Path(path)
