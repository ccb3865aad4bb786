"""`python -m ignav.bench pretrain`: pretraining throughput and the share of it spent in the simulator.

Runs the pretraining step of `conf/pretrain.yaml` (tiny encoder, 64x64 views by default) on pairs
rendered on the fly. After a warm-up (the first banks are built and a few steps run, so numba
compilation and the one-off start are excluded), it times a window of steps whose length is a
whole number of bank rebuild periods (refresh_every / slots), so the scene rebuilds it contains are
exactly the steady-state share.

Keys: samples_per_s ((observation, goal) pairs per second of wall time over the window),
sim_share (share of the window spent building banks and assembling batches: rendering, distance
fields, visibility), step_s (seconds per step), bank_build_s (mean seconds per bank rebuild),
render_size, image_size, steps; without --quick also the same figures at 128x128 views (`*_128`).
"""

from __future__ import annotations

import tempfile
import time

import torch
from hydra import compose, initialize_config_dir

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav import CONF_DIR
from ignav.data.pairs import PairSampler
from ignav.models.pretrainer import (
    _optimizer,
    _set_lr,
    build_pretrain_model,
    pretrain_pair_config,
    scene_ranges,
    train_step,
)

CONF = CONF_DIR
WARMUP = 5


def _measure(overrides: list[str], periods: int) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("pretrain", overrides=overrides)
    p = cfg.pretrain
    torch.set_num_threads(int(cfg.torch_threads))
    encoder, head = build_pretrain_model(cfg)
    opt = _optimizer(cfg, encoder, head)
    sampler = PairSampler(
        pretrain_pair_config(cfg),
        scene_ranges(cfg)[0],
        slots=int(p.slots),
        refresh_every=int(p.refresh_every),
        batch_size=int(p.batch_size),
        retrieval=int(p.retrieval),
        seed=int(p.seed),
        visible_share=float(p.get("visible_share", 0.0)),
    )
    period = max(int(p.refresh_every) // int(p.slots), 1)
    steps = periods * period
    for step in range(WARMUP):
        train_step(encoder, head, opt, sampler.batch(step), True)
    builds_before = len(sampler.scene_seeds)
    render_before = sampler.render_s
    sim = 0.0
    t0 = time.perf_counter()
    for step in range(WARMUP, WARMUP + steps):
        t = time.perf_counter()
        batch = sampler.batch(step)
        sim += time.perf_counter() - t
        _set_lr(opt, cfg, step)
        train_step(encoder, head, opt, batch, True)
    total = time.perf_counter() - t0
    builds = len(sampler.scene_seeds) - builds_before
    return {
        "samples_per_s": steps * int(p.batch_size) / total,
        "sim_share": sim / total,
        "step_s": total / steps,
        "bank_build_s": (sampler.render_s - render_before) / max(builds, 1),
        "render_size": int(p.render_size),
        "image_size": int(p.image_size),
        "steps": steps,
    }


def run(quick: bool = False) -> dict:
    """Measure and return the figures (see the module docstring for the keys)."""
    with tempfile.TemporaryDirectory() as tmp:
        base = [f"pretrain.out_dir={tmp}/out"]
        result = _measure(base, periods=1 if quick else 2)
        if not quick:
            big = _measure([*base, "+experiment=pretrain_tiny128"], periods=1)
            result.update({f"{k}_128": v for k, v in big.items() if k not in ("steps",)})
    return result
