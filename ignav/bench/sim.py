"""`python -m ignav.bench sim`: GridHouse render and env-step throughput, and scene build time.

The machines here are shared, so a plain wall-clock rate mostly measures how much of a core the
scheduler lent us. The headline figures therefore follow timeit's advice: the work is cut into
small batches that do identical work on every repeat (same poses, same replayed actions), each
batch keeps its fastest repeat, and the rate is total work over the sum of those minima, i.e. the
throughput of one core when it is ours. The plain wall-clock rate of the same run is reported
too (`*_wall`), so the two can be compared. Everything runs after a warm-up, so numba
compilation and cache loading are excluded; the render kernel is serial (one thread).

Keys: render_fps (128x128 RGB frames over random poses in three scenes), env_steps_per_s
(GridHouseEnv.step with random actions: collision check, geodesic distance, rendering the
observation, metrics; resets untimed), scene_build_s (make_scene + NavGrid + one distance field,
fastest of the repeats), plus render_fps_wall and env_steps_per_s_wall.
"""

from __future__ import annotations

import time

import numpy as np

from ignav.sim.agent import heading_rad
from ignav.sim.env import GridHouseEnv, load_scene
from ignav.sim.episodes import sample_episodes
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene
from ignav.task import DIFFICULTIES, MOVE_FORWARD, PATH_TYPES, TURN_LEFT, TURN_RIGHT

SEEDS = (0, 1, 2)
BATCH = 50


def _poses(nav: NavGrid, n: int, rng: np.random.Generator) -> np.ndarray:
    """Random (x, y, heading) in the largest free component (nav cell centres)."""
    ij = np.argwhere(nav.labels == nav.largest_component)
    pick = ij[rng.integers(len(ij), size=n)]
    heads = np.array([heading_rad(k) for k in rng.integers(12, size=n)])
    return np.stack([(pick[:, 1] + 0.5) * nav.cell, (pick[:, 0] + 0.5) * nav.cell, heads], 1)


def _rates(times: np.ndarray, count: int) -> tuple[float, float]:
    """(best-of-repeats rate, plain wall rate) from batch times [repeats, batches]."""
    return count / times.min(0).sum(), count * times.shape[0] / times.sum()


def bench_render(frames: int, repeats: int) -> tuple[float, float]:
    """128x128 RGB frames per second: (best-of-repeats, wall)."""
    rng = np.random.default_rng(0)
    batches = []
    for seed in SEEDS:
        scene, nav = load_scene(f"gridhouse/{seed}")
        renderer = Renderer(scene)
        poses = _poses(nav, frames // len(SEEDS), rng)
        batches += [(renderer, poses[k : k + BATCH]) for k in range(0, len(poses), BATCH)]
    batches[0][0].render(*batches[0][1][0])  # warm-up (loads the compiled kernel)
    times = np.zeros((repeats, len(batches)))
    for rep in range(repeats):
        for b, (renderer, poses) in enumerate(batches):
            t = time.perf_counter()
            for x, y, h in poses:
                renderer.render(x, y, h)
            times[rep, b] = time.perf_counter() - t
    return _rates(times, sum(len(p) for _, p in batches))


def bench_env(steps: int, repeats: int) -> tuple[float, float]:
    """GridHouseEnv steps per second with random actions: (best-of-repeats, wall)."""
    scene, nav = load_scene("gridhouse/0")
    quotas = {(p, d): 2 for p in PATH_TYPES for d in DIFFICULTIES}
    episodes = sample_episodes(scene, nav, quotas, seed=0)
    rng = np.random.default_rng(0)
    actions = rng.choice([MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], size=steps).tolist()
    env = GridHouseEnv(episodes)
    env.reset(seed=0)
    env.step(MOVE_FORWARD)  # warm-up
    n_batches = -(-steps // BATCH)
    times = np.zeros((repeats, n_batches))
    for rep in range(repeats):
        env = GridHouseEnv(episodes)  # same episode order every repeat: identical work per batch
        env.reset()
        for b in range(n_batches):
            elapsed = 0.0
            for a in actions[b * BATCH : (b + 1) * BATCH]:
                t = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(a)
                elapsed += time.perf_counter() - t
                if terminated or truncated:
                    env.reset()
            times[rep, b] = elapsed
    return _rates(times, steps)


def bench_build(repeats: int) -> float:
    """Seconds to generate a scene, its NavGrid and one distance field (fastest repeat)."""
    warm = NavGrid(make_scene(99))
    warm.distance_field(warm.cell_center(*np.argwhere(warm.free)[0]))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        scene = make_scene(1000)
        nav = NavGrid(scene)
        i, j = np.argwhere(nav.labels == nav.largest_component)[0]
        nav.distance_field(nav.cell_center(int(i), int(j)))
        best = min(best, time.perf_counter() - t)
    return best


def run(quick: bool = False) -> dict:
    """Measure and return the figures (see the module docstring for the keys)."""
    frames, steps, repeats = (600, 600, 4) if quick else (1500, 1500, 12)
    render_fps, render_wall = bench_render(frames, repeats)
    env_rate, env_wall = bench_env(steps, repeats)
    return {
        "render_fps": render_fps,
        "env_steps_per_s": env_rate,
        "scene_build_s": bench_build(repeats),
        "render_fps_wall": render_wall,
        "env_steps_per_s_wall": env_wall,
    }
