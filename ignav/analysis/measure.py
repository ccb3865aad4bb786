"""Measuring the experts: Success / SPL / path length per category on sampled episodes.

`python -m ignav.analysis.measure --scenes 10 --episodes 4` rolls the exploring expert and the oracle out
on episodes sampled in test-range scenes (no RGB rendered; the explorer renders its own depth) and
prints one Markdown table.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from ignav.errors import IgnavError, exit_on_error
from ignav.sim.agent import AgentState, heading_index, step_agent
from ignav.sim.env import DEFAULT_STEP_LIMITS, load_scene
from ignav.sim.episodes import sample_episodes
from ignav.sim.experts import check_expert_kind, explorer_config, make_expert
from ignav.sim.explorer import ExplorerConfig
from ignav.sim.metrics import spl
from ignav.sim.render import Renderer
from ignav.sim.scenes import Scene
from ignav.task import DIFFICULTIES, MOVE_FORWARD, PATH_TYPES, STOP


def rollout(
    scene: Scene, nav, episode, expert, step_limit: int, success_distance: float = 1.0
) -> dict:
    """Run an expert on one episode without rendering RGB; Habitat measures like the env's."""

    field = nav.distance_field(episode.goal_position)
    state = AgentState(*episode.start_position, heading_index(episode.start_heading))
    geodesic = field.distance(state.x, state.y)
    path_length, collided, success, steps, n_collisions = 0.0, False, False, 0, 0
    actions = []
    while steps < step_limit:
        a = expert.next_action(state, collided)
        actions.append(a)
        steps += 1
        if a == STOP:
            success = field.distance(state.x, state.y) < success_distance
            break
        new, collided = step_agent(nav, state, a)
        n_collisions += collided
        if a == MOVE_FORWARD and not collided:
            path_length += math.hypot(new.x - state.x, new.y - state.y)
        state = new
    return {
        "success": bool(success),
        "spl": spl(float(success), geodesic, path_length),
        "path_length": path_length,
        "geodesic": geodesic,
        "steps": steps,
        "collisions": n_collisions,
        "final_distance": field.distance(state.x, state.y),
        "actions": actions,
        "goal_seen": bool(getattr(expert, "goal_seen", True)),
    }


def measure(
    scene_seeds,
    per_category: int,
    kinds=("explorer", "oracle"),
    explorer: dict | None = None,
    step_limits: dict[str, int] | None = None,
    success_distance: float = 1.0,
    scene_cfg=None,
    progress=None,
) -> dict[str, list[dict]]:
    """Roll each expert kind out on `per_category` sampled episodes per category of each scene.

    Episodes come from `sample_episodes(scene, nav, quotas, seed=scene_seed)`. Returns
    {kind: [per-episode result with path_type, difficulty, episode_id]}.
    """

    limits = dict(DEFAULT_STEP_LIMITS if step_limits is None else step_limits)
    cfg = explorer_config(explorer)
    for k in kinds:
        check_expert_kind(k)
    out: dict[str, list[dict]] = {k: [] for k in kinds}
    quotas = {(p, d): int(per_category) for p in PATH_TYPES for d in DIFFICULTIES}
    for seed in scene_seeds:
        scene, nav = load_scene(f"gridhouse/{int(seed)}", scene_cfg)
        renderer = Renderer(scene, cfg.depth_size, cfg.depth_size, cfg.hfov_deg, cfg.camera_height)
        for ep in sample_episodes(scene, nav, quotas, seed=int(seed)):
            for kind in kinds:
                expert = make_expert(
                    kind, scene, nav, ep.goal_position, ep.goal_heading, cfg.stop_radius, cfg,
                    renderer=renderer,
                )  # fmt: skip
                t0 = time.perf_counter()
                r = rollout(scene, nav, ep, expert, limits[ep.difficulty], success_distance)
                r.update(
                    episode_id=ep.episode_id,
                    path_type=ep.path_type,
                    difficulty=ep.difficulty,
                    seconds=time.perf_counter() - t0,
                )
                out[kind].append(r)
                if progress is not None:
                    progress(kind, r)
    return out


def summary_table(results: dict[str, list[dict]]) -> str:
    """Markdown table: success, SPL, path length, steps per expert x path type x difficulty."""

    lines = [
        "| expert | path type | difficulty | episodes | success | SPL | path length (m) | steps | "
        "ms/step |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for kind, rows in results.items():
        groups = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES] + [("all", "all")]
        for p, d in groups:
            sel = [
                r for r in rows if p in ("all", r["path_type"]) and d in ("all", r["difficulty"])
            ]
            if not sel:
                continue
            steps = sum(r["steps"] for r in sel)
            lines.append(
                f"| {kind} | {p} | {d} | {len(sel)} | "
                f"{100 * np.mean([r['success'] for r in sel]):.1f}% | "
                f"{np.mean([r['spl'] for r in sel]):.3f} | "
                f"{np.mean([r['path_length'] for r in sel]):.2f} | {steps / len(sel):.1f} | "
                f"{1000 * sum(r['seconds'] for r in sel) / max(steps, 1):.1f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """`python -m ignav.analysis.measure`: measure the explorer and the oracle on test-range scenes."""
    p = argparse.ArgumentParser(prog="python -m ignav.analysis.measure", description=main.__doc__)
    p.add_argument("--scenes", type=int, default=10, help="number of scenes (default 10)")
    p.add_argument("--seed-start", type=int, default=200000, help="first scene seed (test range)")
    p.add_argument("--episodes", type=int, default=4, help="episodes per category per scene")
    p.add_argument("--view-range", type=float, default=ExplorerConfig.view_range)
    p.add_argument("--experts", default="explorer,oracle", help="comma-separated expert kinds")
    p.add_argument("--verbose", action="store_true", help="one line per episode")
    args = p.parse_args(argv)

    with exit_on_error():
        kinds = [k.strip() for k in args.experts.split(",") if k.strip()]
        for k in kinds:
            check_expert_kind(k)
        if args.scenes < 1 or args.episodes < 1:
            raise IgnavError("--scenes and --episodes must be positive")

        def show(kind, r):
            print(
                f"{kind:8s} {r['episode_id']} {r['path_type']}/{r['difficulty']} "
                f"success={r['success']} spl={r['spl']:.2f} steps={r['steps']} "
                f"seen={r['goal_seen']} {r['seconds']:.2f}s",
                file=sys.stderr,
                flush=True,
            )

        seeds = range(args.seed_start, args.seed_start + args.scenes)
        results = measure(
            seeds, args.episodes, kinds, {"view_range": args.view_range},
            progress=show if args.verbose else None,
        )  # fmt: skip
        print(
            f"scenes {args.seed_start}..{args.seed_start + args.scenes - 1}, {args.episodes} "
            f"episode(s) per category per scene, view_range {args.view_range} m"
        )
        print(summary_table(results), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
