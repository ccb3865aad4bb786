"""`python -m ignav.analysis.demo`: run the expert on one GridHouse episode and save frames and a map.

Writes into `outputs/demo/` (or `--out`): `frame_XXX.png` (the agent's views along the expert's
path), `goal.png` (the goal image), `strip.png` (start, middle, last view and goal side by side)
and `topdown.png` (scene, shortest path, the expert's path, start and goal). The folder is built
aside and renamed into place, so an interrupted run never leaves a half-written demo.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from ignav.errors import IgnavError, exit_on_error
from ignav.io import atomic_dir
from ignav.sim.env import GridHouseEnv, load_scene
from ignav.sim.episodes import sample_episodes
from ignav.sim.nav import ShortestPathFollower
from ignav.sim.topdown import draw_topdown
from ignav.task import DIFFICULTIES, PATH_TYPES


def run_demo(
    out: str | Path,
    seed: int = 0,
    path_type: str = "curved",
    difficulty: str = "hard",
    frames: int = 8,
) -> Path:
    """Run the expert on one sampled episode and write the demo images; returns the folder."""
    if path_type not in PATH_TYPES or difficulty not in DIFFICULTIES:
        raise IgnavError(
            f"category must be one of {PATH_TYPES} x {DIFFICULTIES}, got {path_type}/{difficulty}"
        )
    if frames < 1:
        raise IgnavError(f"--frames must be >= 1, got {frames}")
    scene, nav = load_scene(f"gridhouse/{seed}")
    episode = sample_episodes(scene, nav, {(path_type, difficulty): 1}, seed=seed)[0]
    env = GridHouseEnv([episode])
    obs, info = env.reset(seed=seed)
    expert = ShortestPathFollower(env.nav, episode.goal_position, episode.goal_heading)
    views = [obs["rgb"]]
    while True:
        obs, _, terminated, truncated, info = env.step(expert.next_action(env.state))
        views.append(obs["rgb"])
        if terminated or truncated:
            break
    keep = np.unique(np.linspace(0, len(views) - 1, min(frames, len(views))).round().astype(int))
    out = Path(out)
    with atomic_dir(out) as tmp:
        for k in keep:
            iio.imwrite(tmp / f"frame_{k:03d}.png", views[k])
        iio.imwrite(tmp / "goal.png", obs["goal_rgb"])
        strip = [views[0], views[len(views) // 2], views[-1], obs["goal_rgb"]]
        iio.imwrite(tmp / "strip.png", np.concatenate(strip, axis=1))
        iio.imwrite(
            tmp / "topdown.png",
            draw_topdown(
                scene,
                path=env.path,
                shortest_path=env.shortest_path(),
                start=(*episode.start_position, episode.start_heading),
                goal=(*episode.goal_position, episode.goal_heading),
            ),
        )
    print(
        f"episode {episode.episode_id} in {episode.scene_id} ({episode.path_type}/{episode.difficulty}, "
        f"geodesic {episode.geodesic_distance:.2f} m): expert success={info['success']} "
        f"spl={info['spl']:.3f} in {info['num_steps']} steps"
    )
    print(f"wrote {len(keep)} frames, goal.png, strip.png and topdown.png to {out.resolve()}")
    return out


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(
        prog="python -m ignav.analysis.demo", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--out", default="outputs/demo", help="output folder (default outputs/demo)"
    )
    parser.add_argument("--seed", type=int, default=0, help="scene seed (scene gridhouse/<seed>)")
    parser.add_argument("--path-type", default="curved", choices=PATH_TYPES)
    parser.add_argument("--difficulty", default="hard", choices=DIFFICULTIES)
    parser.add_argument("--frames", type=int, default=8, help="how many views to save")
    args = parser.parse_args(argv)
    with exit_on_error():
        run_demo(args.out, args.seed, args.path_type, args.difficulty, args.frames)
    return 0


if __name__ == "__main__":
    sys.exit(main())
