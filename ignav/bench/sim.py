"""`python -m ignav.bench sim`: GridHouse render and env-step throughput, and scene build time.

Every figure is the best of a few repeats (machines here are shared, so the minimum time is the
least noisy estimate of what the code costs), measured after a warm-up so numba compilation and
cache loading are excluded. Rendering is single-threaded by construction (the kernel is serial).

Keys: render_fps (128x128 RGB frames per second over random poses in three scenes),
env_steps_per_s (GridHouseEnv.step with random actions: collision check, distance to goal,
rendering the observation, metrics), scene_build_s (make_scene + NavGrid + one distance field).
"""

from __future__ import annotations

import time

import numpy as np

from ignav.sim.agent import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, heading_rad
from ignav.sim.env import GridHouseEnv, load_scene
from ignav.sim.episodes import DIFFICULTIES, PATH_TYPES, sample_episodes
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene

SEEDS = (0, 1, 2)


def _poses(nav: NavGrid, n: int, rng: np.random.Generator) -> np.ndarray:
    ij = np.argwhere(nav.labels == nav.largest_component)
    pick = ij[rng.integers(len(ij), size=n)]
    heads = np.array([heading_rad(k) for k in rng.integers(12, size=n)])
    return np.stack([(pick[:, 1] + 0.5) * nav.cell, (pick[:, 0] + 0.5) * nav.cell, heads], 1)


def _best_rate(fn, count: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best


def bench_render(frames: int, repeats: int) -> float:
    """128x128 RGB frames per second."""
    rng = np.random.default_rng(0)
    jobs = []
    for seed in SEEDS:
        scene, nav = load_scene(f"gridhouse/{seed}")
        jobs.append((Renderer(scene), _poses(nav, frames // len(SEEDS), rng)))
    jobs[0][0].render(*jobs[0][1][0])  # warm-up (loads the compiled kernel)

    def run():
        for renderer, poses in jobs:
            for x, y, h in poses:
                renderer.render(x, y, h)

    return _best_rate(run, sum(len(p) for _, p in jobs), repeats)


def bench_env(steps: int, repeats: int) -> float:
    """GridHouseEnv steps per second with random actions (resets not timed)."""
    scene, nav = load_scene("gridhouse/0")
    quotas = {(p, d): 2 for p in PATH_TYPES for d in DIFFICULTIES}
    env = GridHouseEnv(sample_episodes(scene, nav, quotas, seed=0))
    rng = np.random.default_rng(0)
    actions = rng.choice([MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], size=steps).tolist()
    env.reset(seed=0)
    env.step(MOVE_FORWARD)
    best = float("inf")
    for _ in range(repeats):
        env.reset()
        elapsed = 0.0
        for a in actions:
            t = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(a)
            elapsed += time.perf_counter() - t
            if terminated or truncated:
                env.reset()
        best = min(best, elapsed)
    return steps / best


def bench_build(repeats: int) -> float:
    """Seconds to generate a scene, its NavGrid and one distance field."""
    warm = NavGrid(make_scene(99))
    warm.distance_field(warm.cell_center(*np.argwhere(warm.free)[0]))
    best = float("inf")
    for k in range(repeats):
        t = time.perf_counter()
        scene = make_scene(1000 + k)
        nav = NavGrid(scene)
        i, j = np.argwhere(nav.labels == nav.largest_component)[0]
        nav.distance_field(nav.cell_center(int(i), int(j)))
        best = min(best, time.perf_counter() - t)
    return best


def run(quick: bool = False) -> dict:
    """Measure and return {render_fps, env_steps_per_s, scene_build_s}."""
    frames, steps, repeats = (600, 600, 3) if quick else (6000, 5000, 5)
    return {
        "render_fps": bench_render(frames, repeats),
        "env_steps_per_s": bench_env(steps, repeats),
        "scene_build_s": bench_build(repeats),
    }
