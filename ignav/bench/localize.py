"""`python -m ignav.bench localize`: goal-localiser pairs per second on one core.

The pairs are the held-out kind (`ignav.localize.pairs`: views 0.3-5 m around goal poses) in three
study test scenes, built once and untimed. Following `ignav.bench.sim`, the work is cut into
batches of 32 pairs that do identical work on every repeat; each batch keeps its fastest repeat and
the rate is pairs over the sum of those minima (`pairs_per_s`), beside the plain wall-clock rate
(`pairs_per_s_wall`). Numba compilation and cache loading are excluded (a warm-up pair first).
"""

from __future__ import annotations

import time

import numpy as np

from ignav.localize import build_localizer
from ignav.localize.pairs import PairSpec, concat, scene_pairs
from ignav.sim.env import load_scene

SCENES = (200000, 200001, 200002)
BATCH = 32


def _pairs(goals_per_scene: int):
    parts = []
    for seed in SCENES:
        _, nav = load_scene(f"gridhouse/{seed}")
        rng = np.random.default_rng(seed)
        cells = nav.standable_points()
        pick = cells[rng.integers(len(cells), size=goals_per_scene)]
        goals = [(float(x), float(y), float(rng.uniform(-np.pi, np.pi))) for x, y in pick]
        parts.append(scene_pairs(seed, goals, PairSpec(), 0))
    return concat(parts)


def run(quick: bool = False, name: str = "geometric") -> dict:
    """Figures of `localizer=name` with its default settings."""
    pairs = _pairs(8 if quick else 32)
    localizer = build_localizer(name)
    localizer.estimate(pairs.goal_rgb[:1], pairs.rgb[:1])
    batches = [slice(k, k + BATCH) for k in range(0, len(pairs), BATCH)]
    repeats = 2 if quick else 3
    times = np.zeros((repeats, len(batches)))
    for rep in range(repeats):
        for b, sl in enumerate(batches):
            start = time.perf_counter()
            localizer.estimate(pairs.goal_rgb[sl], pairs.rgb[sl])
            times[rep, b] = time.perf_counter() - start
    n = len(pairs)
    return {
        "localizer": name,
        "pairs": n,
        "image_size": int(pairs.rgb.shape[1]),
        "pairs_per_s": float(n / times.min(0).sum()),
        "pairs_per_s_wall": float(n * repeats / times.sum()),
    }
