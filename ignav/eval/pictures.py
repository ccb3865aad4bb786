"""Pictures of evaluated episodes: a video of each picked episode and its final-path PNG."""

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
