"""`python -m ignav.bench localize`: goal-localiser pairs per second on one core.

The pairs are the held-out kind (`ignav.localize.pairs`: views 0.3-5 m around goal poses) in three
study test scenes, built once and untimed. Following `ignav.bench.sim`, the work is cut into
batches of 32 pairs (`--batch`) that do identical work on every repeat; each batch keeps its
fastest repeat and the rate is pairs over the sum of those minima (`pairs_per_s`), beside the plain
wall-clock rate (`pairs_per_s_wall`) and the same minima in process CPU time (`pairs_per_s_cpu`:
steadier on a shared machine, where other jobs stretch the wall clock). Numba compilation and cache loading are excluded (a warm-up pair first).
`--localizer learned` runs the learned one with torch on one thread (its network sees each run of
one repeated goal image once; here three views share each goal: about 1.3 images per pair);
`--threads N` spreads its network batches and fit pairs over N threads, torch's own pool kept at
one (then the wall-clock rate is the one to read: CPU time adds the threads up).
"""

from __future__ import annotations

import time

import numpy as np

from ignav.errors import IgnavError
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


def run(quick: bool = False, name: str = "geometric", batch: int = BATCH, threads: int = 1) -> dict:
    """Figures of `localizer=name` with its default settings, `batch` pairs a call; `threads`
    (learned only): `LearnedConfig.threads`, torch itself on one thread."""
    if not (isinstance(batch, int) and not isinstance(batch, bool) and batch >= 1):
        raise IgnavError(f"--batch must be an integer >= 1, got {batch!r}")
    if not (isinstance(threads, int) and not isinstance(threads, bool) and threads >= 1):
        raise IgnavError(f"--threads must be an integer >= 1, got {threads!r}")
    if threads > 1 and name != "learned":
        raise IgnavError(f"--threads applies to --localizer learned only, not {name}")
    pairs = _pairs(8 if quick else 32)
    localizer = build_localizer(name, **({"threads": threads} if threads > 1 else {}))
    if name == "learned":
        import torch

        torch.set_num_threads(1)  # one core, as the geometric figure; --threads: the localiser's
    localizer.estimate(pairs.goal_rgb[:1], pairs.rgb[:1])
    batches = [slice(k, k + batch) for k in range(0, len(pairs), batch)]
    repeats = 2 if quick else 3
    times = np.zeros((repeats, len(batches)))
    cpu = np.zeros((repeats, len(batches)))
    for rep in range(repeats):
        for b, sl in enumerate(batches):
            start, start_cpu = time.perf_counter(), time.process_time()
            localizer.estimate(pairs.goal_rgb[sl], pairs.rgb[sl])
            times[rep, b] = time.perf_counter() - start
            cpu[rep, b] = time.process_time() - start_cpu
    n = len(pairs)
    return {
        "localizer": name,
        "pairs": n,
        "batch": batch,
        "threads": threads,
        "image_size": int(pairs.rgb.shape[1]),
        "pairs_per_s": float(n / times.min(0).sum()),
        "pairs_per_s_wall": float(n * repeats / times.sum()),
        "pairs_per_s_cpu": float(n / cpu.min(0).sum()),
    }
