"""`python -m ignav.bench train`: training samples/s with cached features vs encoding images on the fly.

Both variants train the same GCBC Transformer (paper size) with the same batch (16 windows of T=8)
through the same TrajectoryDataModule, side by side in one run: "cached" gathers float16 features held
in memory; "on the fly" reads the raw frames from the zarr store and runs the frozen encoder on them
every step. The store is synthetic (random frames; cached feature values are random too, which does
not change their cost). Timings use one CPU thread (training's default). The encoder is DINOv2 ViT-B/14-reg (ViT-S/14-reg with --quick) with seeded
random weights: pretrained weights cost the same and may not be on this machine.

Figures: cached_samples_per_s, onthefly_samples_per_s, speedup (cached / on the fly), data_share
(share of a cached step spent waiting for the batch; target < 10%). With `--context 8,16,32,64`
the cached variant is also timed per context length T (the policy built with T positions, windows
of T steps): `cached_samples_per_s_per_T` (windows/s) and `cached_steps_per_s_per_T` (windows/s x T).

End to end (`e2e_*`): the quickstart-size goal-fused CNN (`encoder=fused_cnn`, trainable, 64x64)
and the quickstart decoder (`model=transformer_small`) trained together from images through the
same DataModule (`source=images`, images held in memory at 64x64), batches of 16 windows of T=8:
`e2e_frames_per_s` (observation frames per second of wall time; the goal of each window is encoded
too and not counted), `e2e_cpu_frames_per_s` (the same per CPU second of this process, which other
load on a shared machine disturbs less) and `e2e_shares`, where a step's time goes: data (batch
gather), augment, encoder forward, policy forward + loss, backward (encoder and policy), optimiser.
Target: e2e_frames_per_s >= 1000 on a 2-core CPU.

`run(device=...)` trains on that device ("auto": CUDA if present; batches are moved there and GPU
work is synchronised before each step's time is read); `cached_steps_per_s` is optimiser steps/s
of the cached variant (batches of 16). `encoder` picks another DINOv2 config; `tiny=True` is a
smoke test of seconds (tiny encoder and decoder, a few steps; figures meaningless); `budget` (an
`ignav.bench.budget.Budget`) cuts the timed loops short once spent (`stopped_early` says where).
"""

from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav import CONF_DIR
from ignav.data.datamodule import TrajectoryDataModule
from ignav.data.features_cache import FeatureWriter
from ignav.data.synthetic import write_synthetic_store

CONF = CONF_DIR
BATCH, T, IMAGE = 16, 8, 128
# tiny=True: a decoder small enough for a smoke test of the whole benchmark in seconds.
TINY_POLICY = (
    "model.policy.n_layers=1",
    "model.policy.d_model=32",
    "model.policy.n_heads=2",
    "model.policy.d_ff=64",
    "model.policy.feature_hidden=64",
)


def _never() -> bool:
    return False


def _to(batch: dict, device: torch.device) -> dict:
    return {
        k: v.to(device, non_blocking=True) if torch.is_tensor(v) else v for k, v in batch.items()
    }


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _write_store(path: Path, num_episodes: int, steps: int, key: str, dim: int) -> None:
    write_synthetic_store(path, [steps] * num_episodes, IMAGE, attrs={"data_name": "bench"})
    rng = np.random.default_rng(0)
    E, N = num_episodes, num_episodes * steps
    feats = FeatureWriter(path, key, dim, {"encoder": "bench"})
    feats.write("frames", 0, rng.standard_normal((N, dim)).astype(np.float16))
    feats.write("goals", 0, rng.standard_normal((E, dim)).astype(np.float16))
    feats.finalize()


def _measure(module, loader, steps: int, warmup: int = 1, over=_never) -> tuple[float, float]:
    """(seconds per step, seconds per step spent waiting for data) over `steps` timed steps (fewer
    once `over()`, after the first), on the module's device."""
    device = module.device
    opt = torch.optim.AdamW(module.policy.parameters(), lr=1e-4)
    module.train()
    it = iter(loader)
    data_s = total_s = 0.0
    done = 0
    for i in range(warmup + steps):
        if done and over():
            break
        t0 = time.perf_counter()
        try:
            batch = next(it)
        except StopIteration:
            it = iter(loader)
            batch = next(it)
        batch = _to(batch, device)
        t1 = time.perf_counter()
        logits = module(batch)
        loss = F.cross_entropy(logits[batch["mask"]], batch["target"][batch["mask"]])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        _sync(device)
        t2 = time.perf_counter()
        if i >= warmup:
            data_s += t1 - t0
            total_s += t2 - t0
            done += 1
    return total_s / done, data_s / done


def _measure_e2e(
    module, loader, steps: int, warmup: int = 2, over=_never
) -> tuple[float, float, dict]:
    """(wall s per step, CPU s per step, share of each phase) of end-to-end training steps (fewer
    once `over()`, after the first); GPU work is synchronised at each phase's end."""
    device = module.device
    opt = module.configure_optimizers()
    opt = opt["optimizer"] if isinstance(opt, dict) else opt
    module.train()
    phases = dict.fromkeys(("data", "augment", "encoder", "policy", "backward", "optimizer"), 0.0)
    it = iter(loader)
    wall = cpu = 0.0
    done = 0
    for i in range(warmup + steps):
        if done and over():
            break
        t = [time.perf_counter()]
        c0 = time.process_time()
        try:
            batch = next(it)
        except StopIteration:
            it = iter(loader)
            batch = next(it)
        batch = _to(batch, device)
        _sync(device)
        t.append(time.perf_counter())
        obs_rgb, goal_rgb = batch["obs_rgb"], batch["goal_rgb"]
        B, T = obs_rgb.shape[:2]
        obs_rgb = obs_rgb.flatten(0, 1)
        aug = module.encoder.augment
        if aug.enabled:
            gen = aug.generator(i)
            obs_rgb, goal_rgb = aug(obs_rgb, gen), aug(goal_rgb, gen)
        _sync(device)
        t.append(time.perf_counter())
        # What GCBCModule._inputs does, phase by phase.
        goals = goal_rgb.repeat_interleave(T, dim=0) if module.goal_fused else None
        obs = module._encode(obs_rgb, goals).view(B, T, -1)
        goal = module._encode(goal_rgb, goal_rgb)
        _sync(device)
        t.append(time.perf_counter())
        logits = module.policy(goal, obs, batch["prev_actions"])
        loss = F.cross_entropy(logits[batch["mask"]], batch["target"][batch["mask"]])
        _sync(device)
        t.append(time.perf_counter())
        opt.zero_grad(set_to_none=True)
        loss.backward()
        _sync(device)
        t.append(time.perf_counter())
        opt.step()
        _sync(device)
        t.append(time.perf_counter())
        if i >= warmup:
            for name, a, b in zip(phases, t, t[1:]):
                phases[name] += b - a
            wall += t[-1] - t[0]
            cpu += time.process_time() - c0
            done += 1
    return wall / done, cpu / done, {k: v / wall for k, v in phases.items()}


def run_e2e(quick: bool = False, device: str = "cpu", over=_never, tiny: bool = False) -> dict:
    """End-to-end figures of the quickstart-size goal-fused CNN + decoder at 64x64."""
    from ignav.data.featurize import resolve_device

    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        overrides = ["+experiment=e2e_fused_cnn", "model=transformer_small"]
        cfg = compose("train", overrides=[*overrides, *(TINY_POLICY if tiny else ())])
    torch.manual_seed(0)
    module = instantiate(cfg.model).to(resolve_device(device))
    size = int(cfg.encoder.image_size)
    with tempfile.TemporaryDirectory(prefix="ignav-bench-e2e-") as tmp:
        path = Path(tmp) / "train.zarr"
        episodes = BATCH if tiny else BATCH * 4
        write_synthetic_store(path, [3 * T] * episodes, IMAGE, attrs={"data_name": "bench"})
        dm = TrajectoryDataModule(
            tmp, "none", context_length=T, batch_size=BATCH, source="images", image_size=size
        )
        dm.dataset("train")
        steps = 2 if tiny else 8 if quick else 30
        step, cpu_step, shares = _measure_e2e(
            module, dm.train_dataloader(), steps, warmup=1 if tiny else 2, over=over
        )
    return {
        "e2e_frames_per_s": BATCH * T / step,
        "e2e_cpu_frames_per_s": BATCH * T / cpu_step,
        "e2e_shares": shares,
        "e2e_encoder": module.encoder.key,
        "e2e_image_size": size,
        "e2e_encoder_params": sum(p.numel() for p in module.encoder.parameters()),
        "e2e_policy_params": module.policy.num_parameters(),
    }


def _compose(encoder: str, T: int, extra: tuple[str, ...] = ()):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(
            "train",
            overrides=[
                "model=transformer",  # the paper-size policy
                "goal=image",  # the synthetic batches carry no step inputs
                f"encoder={encoder}",
                "encoder.pretrained=false",
                "encoder.weights=null",
                f"datamodule.context_length={T}",
                *extra,
            ],
        )


def _per_context(encoder: str, lengths: list[int], steps: int) -> dict[str, float]:
    """Cached-feature training windows/s for each context length T."""
    out = {}
    for T_ in lengths:
        torch.manual_seed(0)
        module = instantiate(_compose(encoder, T_).model)
        key, dim = module.encoder.key, module.encoder.dim
        with tempfile.TemporaryDirectory(prefix="ignav-bench-train-") as tmp:
            _write_store(
                Path(tmp) / "train.zarr", num_episodes=BATCH * 4, steps=2 * T_, key=key, dim=dim
            )
            dm = TrajectoryDataModule(tmp, key, context_length=T_, batch_size=BATCH)
            dm.dataset("train")
            step, _ = _measure(module, dm.train_dataloader(), steps)
        out[str(T_)] = BATCH / step
        del module
    return out


def run(
    quick: bool = False,
    context: list[int] | None = None,
    device: str = "cpu",
    budget=None,
    tiny: bool = False,
    encoder: str | None = None,
) -> dict:
    """Measure both variants side by side (and cached training per T); return the figures."""
    from ignav.data.featurize import resolve_device

    logging.getLogger("ignav.models.encoder").setLevel(logging.ERROR)  # the random-weights warning
    # One intra-op thread, as training runs by default (torch_threads=1): on shared cores
    # multi-threaded kernels make both timings erratic.
    torch.set_num_threads(1)
    over = budget.over if budget is not None else _never
    if encoder is None:
        encoder = "dinov2_vits14_reg" if quick else "dinov2_vitb14_reg"
    cfg = _compose(encoder, T, TINY_POLICY if tiny else ())
    torch.manual_seed(0)
    module = instantiate(cfg.model).to(resolve_device(device))
    key, dim = module.encoder.key, module.encoder.dim
    cached_steps, fly_steps = (3, 1) if tiny else (20, 2) if quick else (50, 4)
    with tempfile.TemporaryDirectory(prefix="ignav-bench-train-") as tmp:
        _write_store(
            Path(tmp) / "train.zarr",
            num_episodes=BATCH if tiny else BATCH * 4,
            steps=3 * T,
            key=key,
            dim=dim,
        )
        loaders = {}
        for source in ("features", "images"):
            dm = TrajectoryDataModule(tmp, key, context_length=T, batch_size=BATCH, source=source)
            dm.dataset("train")
            loaders[source] = dm.train_dataloader()
        cached_step, cached_data = _measure(module, loaders["features"], cached_steps, over=over)
        stopped = "budget spent in the cached-feature steps" if over() else None
        fly_step = None
        if not stopped:
            fly_step, _ = _measure(module, loaders["images"], fly_steps, over=over)
            stopped = "budget spent in the on-the-fly steps" if over() else None
    cached = BATCH / cached_step
    fly = BATCH / fly_step if fly_step else None
    e2e, per_t = {}, {}
    if not stopped:
        e2e = run_e2e(quick, device, over, tiny)
        stopped = "budget spent in the end-to-end steps" if over() else None
    if context and not stopped:
        sps = _per_context(encoder, list(context), max(3, cached_steps // 2))
        per_t = {
            "cached_samples_per_s_per_T": sps,
            "cached_steps_per_s_per_T": {t: v * int(t) for t, v in sps.items()},
        }
    return {
        **e2e,
        "cached_samples_per_s": cached,
        "cached_steps_per_s": 1.0 / cached_step,
        "onthefly_samples_per_s": fly,
        "speedup": cached / fly if fly else None,
        "data_share": cached_data / cached_step,
        "encoder": encoder,
        "batch": BATCH,
        "context_length": T,
        "policy_params": module.policy.num_parameters(),
        "device": str(module.device),
        **per_t,
        **({"stopped_early": stopped} if stopped else {}),
    }
