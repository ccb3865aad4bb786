"""`python -m ignav.bench features`: feature-cache job throughput next to the bare encoder forward.

Both run the quickstart encoder over the same frames of a freshly collected GridHouse store, with
the same batch size, interleaved (bare, job, job, bare, ...), keeping each side's fastest run.
The job number includes opening the store, chunked reads, float16 conversion and zarr writes; the
bare number is the encoder forward alone on frames already in memory. Target: ratio >= 0.9.
`cpu_ratio` is the same comparison in CPU seconds of this process, which other load on a shared
machine disturbs less than wall time. `read_images_per_s` times the job's image reads alone (the
same read pieces, with each frame's goal for a goal-fused encoder), and `serial_ratio` is the ratio
a job would reach that reads and then encodes each piece with no overlap and nothing else: where
the measured ratio is below it, the job loses time to something other than its reads.

A goal-fused encoder encodes each frame with its episode's goal image and each goal with itself,
on both sides, as `ignav.features` does. The bare side calls the encoder on those pairs, so it
resizes a goal image again with every frame; the job preprocesses each goal image once per read
piece, so its ratio can exceed 1 (the features are the same).

Also reported for a per-image encoder: place retrieval top-1 among 200 GridHouse views (query = the
view one forward step later; cosine similarity after centring on the gallery mean) for the encoder
and for raw 32x32 pixels, the check behind choosing a grid-pooled recipe for random-weight
encoders (null for a goal-fused encoder, whose features are of (observation, goal) pairs).

The encoder defaults to the quickstart's (the features config's default, `fused_cnn_gridhouse`);
set IGNAV_BENCH_ENCODER to comma-separated features-config overrides to measure another, e.g.
`IGNAV_BENCH_ENCODER=encoder=tiny` or
`IGNAV_BENCH_ENCODER=encoder=dinov2_vits14_reg,encoder.pretrained=false,encoder.recipe.pool=grid2`
(or pass `overrides` to `run`). `run(device=...)` runs the encoder there ("auto": CUDA if present);
`tiny=True` shrinks the store and the repeats to a smoke test of seconds (figures meaningless);
`budget` (an `ignav.bench.budget.Budget`) stops the repeats once it is spent, after at least one
of each side (`stopped_early` then says so).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav import CONF_DIR

CONF = str(CONF_DIR)
BATCH = 64


def compose_features(root: Path, *overrides: str):
    """The `features` app's config with its outputs under `root`."""
    with initialize_config_dir(CONF, version_base="1.3"):
        return compose("features", overrides=[f"paths.root_dir={root}", *overrides])


def collect_bench_store(root: Path, scenes: int, quota: int) -> Path:
    """A small val-split store under `root` (`scenes` scenes, `quota` episodes per category)."""
    from ignav.data.collection import collect_split

    with initialize_config_dir(CONF, version_base="1.3"):
        cfg = compose(
            "collect",
            overrides=[
                f"paths.root_dir={root}",
                "split=val",
                f"data.scenes.val.count={scenes}",
                f"data.episodes_per_category.val={quota}",
                "progress=false",
            ],
        )
    return collect_split(cfg, "val")


def retrieval_views(n: int = 200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(gallery, queries) uint8 [n,128,128,3]: random poses in 4 unseen scenes, and one step on."""
    from ignav.sim.agent import NUM_HEADINGS, AgentState, step_agent
    from ignav.sim.env import load_scene
    from ignav.sim.render import Renderer
    from ignav.task import MOVE_FORWARD

    rng = np.random.default_rng(seed)
    scenes = [load_scene(f"gridhouse/{900000 + i}") for i in range(4)]
    renderers = [Renderer(scene) for scene, _ in scenes]
    gallery, queries = [], []
    while len(gallery) < n:
        k = len(gallery) % len(scenes)
        scene, nav = scenes[k]
        x0, y0, x1, y1 = scene.bounds
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if not nav.is_free(x, y):
            continue
        state = AgentState(float(x), float(y), int(rng.integers(NUM_HEADINGS)))
        moved, collided = step_agent(nav, state, MOVE_FORWARD)
        if collided:
            continue
        gallery.append(renderers[k].render(state.x, state.y, state.heading))
        queries.append(renderers[k].render(moved.x, moved.y, moved.heading))
    return np.stack(gallery), np.stack(queries)


def top1(gallery: torch.Tensor, queries: torch.Tensor) -> float:
    """Share of queries whose nearest gallery feature (centred cosine) is their own place."""
    gallery, queries = gallery.float(), queries.float()
    mu = gallery.mean(0, keepdim=True)
    g, q = F.normalize(gallery - mu, dim=1), F.normalize(queries - mu, dim=1)
    hits = torch.argmax(q @ g.T, dim=1) == torch.arange(len(g), device=g.device)
    return hits.float().mean().item()


def _sync() -> None:
    if torch.cuda.is_available():
        torch.cuda.synchronize()


def _timed(fn) -> tuple[float, float]:
    """(wall seconds, CPU seconds of this process) of fn(), GPU work included."""
    _sync()
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    _sync()
    return time.perf_counter() - wall, time.process_time() - cpu


def _bare(encoder, frames: torch.Tensor, goals: torch.Tensor | None) -> tuple[float, float]:
    """The encoder alone over frames in memory (a goal-fused one: each with its goals' row)."""

    def go():
        for i in range(0, len(frames), BATCH):
            if goals is None:
                encoder(frames[i : i + BATCH])
            else:
                encoder(frames[i : i + BATCH], goals[i : i + BATCH])

    return _timed(go)


def time_feature_job(encoder, store_path: Path) -> tuple[float, float]:
    """(wall s, cpu s) of one feature job over the store, its cached features removed first."""
    from ignav.data.featurize import build_features

    shutil.rmtree(store_path / "features", ignore_errors=True)
    return _timed(lambda: build_features(store_path, encoder, BATCH, progress=False))


def _reads(store_path: Path, fused: bool) -> tuple[float, float]:
    """The feature job's image reads alone: its read pieces of frames (with their goals for a
    goal-fused encoder), then the goals."""
    from ignav.data.featurize import _frames_reader, _pieces, read_size
    from ignav.data.store import TrajectoryStore

    def go():
        store = TrajectoryStore.open(store_path)
        read = _frames_reader(store, fused)
        for _, lo, hi in _pieces("frames", 0, store.num_frames, read_size(BATCH)):
            read(lo, hi)
        for _, lo, hi in _pieces("goals", 0, store.num_episodes, read_size(BATCH)):
            store.read_goals("rgb", slice(lo, hi))

    return _timed(go)


def run(
    quick: bool = False,
    overrides: list[str] | None = None,
    device: str = "cpu",
    budget=None,
    tiny: bool = False,
) -> dict:
    """Measure job and bare images/s for the quickstart encoder (or the one `overrides` or
    IGNAV_BENCH_ENCODER configure) on `device`; returns the figures."""
    from ignav.data.featurize import resolve_device
    from ignav.data.store import TrajectoryStore
    from ignav.models.encoder import build_encoder

    over = budget.over if budget is not None else (lambda: False)
    tmp = Path(tempfile.mkdtemp(prefix="ignav-bench-features-"))
    try:
        scenes, quota = (1, 1) if tiny else (2, 1) if quick else (8, 2)
        store_path = collect_bench_store(tmp, scenes=scenes, quota=quota)
        if overrides is None:
            overrides = os.environ.get("IGNAV_BENCH_ENCODER", "").split(",")
        overrides = [o for o in overrides if o]
        torch_device = resolve_device(device)
        encoder = build_encoder(compose_features(tmp, *overrides).encoder).to(torch_device)
        store = TrajectoryStore.open(store_path)
        goal_images = store.read_goals("rgb", slice(None))
        every = torch.from_numpy(
            np.concatenate([store.read_frames("rgb", 0, store.num_frames), goal_images])
        )
        pairs = None
        if encoder.goal_fused:  # each frame with its episode's goal, each goal with itself
            episode = store.read_frames("episode_index", 0, store.num_frames)
            pairs = torch.from_numpy(np.concatenate([goal_images[episode], goal_images]))
        _bare(encoder, every[:BATCH], None if pairs is None else pairs[:BATCH])  # warm-up
        # Interleave as bare, job, job, bare, ... (so a drift in machine load favours neither) and
        # keep each side's fastest run: other load only ever slows a run down.
        runs: dict[str, list[tuple[float, float]]] = {"b": [], "j": [], "r": []}
        stopped = None
        sides = "bjr" if tiny else "bjrjb" if quick else "bjrjbbjrjb"
        for k, side in enumerate(sides):
            if k >= 3 and over():  # one run of each side first
                stopped = f"budget spent after {k} of {len(sides)} timed runs"
                break
            if side == "b":
                runs[side].append(_bare(encoder, every, pairs))
            elif side == "j":
                runs[side].append(time_feature_job(encoder, store_path))
            else:
                runs[side].append(_reads(store_path, encoder.goal_fused))
        bare, job, reads = (min(w for w, _ in runs[k]) for k in "bjr")
        bare_cpu, job_cpu = (min(c for _, c in runs[k]) for k in "bj")
        images = len(every)
        retrieval = {"place_retrieval_top1": None, "pixels_retrieval_top1": None}
        if not encoder.goal_fused and over():
            stopped = stopped or "budget spent before the retrieval check"
        elif not encoder.goal_fused:
            gallery, queries = retrieval_views(20 if tiny else 100 if quick else 200)
            g, q = torch.from_numpy(gallery), torch.from_numpy(queries)
            small = F.interpolate(torch.cat([g, q]).permute(0, 3, 1, 2).float(), 32, mode="area")
            pix = small.flatten(1)
            retrieval = {
                "place_retrieval_top1": top1(encoder(g), encoder(q)),
                "pixels_retrieval_top1": top1(pix[: len(g)], pix[len(g) :]),
                "retrieval_views": len(g),
            }
        return {
            "encoder": encoder.key,
            "images": images,
            "batch_size": BATCH,
            "job_images_per_s": images / job,
            "bare_images_per_s": images / bare,
            "ratio": bare / job,
            "read_images_per_s": images / reads,
            "serial_ratio": bare / (bare + reads),
            # CPU seconds are less disturbed by other processes on a shared machine than wall time.
            "cpu_ratio": bare_cpu / job_cpu,
            **retrieval,
            "device": str(torch_device),
            **({"stopped_early": stopped} if stopped else {}),
        }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
