"""`python -m ignav.pretrain +experiment=localizer`: train `ColumnNet` for `localizer=learned`.

Every step renders (goal image, view) pairs in train-split scenes (`ignav.data.column_pairs`, a
pure function of (seed, step)) with dense targets for every column of both images: the wall's
perpendicular depth and the column correspondences that the renderer's hit points give. The loss
is a Laplace likelihood of log depth over all columns (L1 divided by the predicted error scale,
plus its log: the network says where it cannot tell the depth), plus an InfoNCE, both ways, over the view's columns for every
goal column with a correspondence (and over the goal's for its view column): the descriptor must
pick the same surface out across views and distances (the matched column's two neighbours, which
show nearly the same surface, are left out of the negatives).

As `ignav.models.pretrainer`: fp32, no dropout, checkpoints to `<out_dir>/checkpoint.pt` (written
to a temporary file, then renamed) every `ckpt_every` steps, resumes from it under the same config,
and a finished run (manifest.json present with as many steps) is a no-op. At the end it writes
model.safetensors, config.json and manifest.json (last), with held-out figures on val-split scenes:
depth error, column-match top-1, and the localiser's bearing figures on held-out pairs
(`ignav.localize.scoring`).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from torch.nn import functional as F
from tqdm import tqdm

from ignav.data.column_pairs import ColumnPairSpec, column_batch, join, scene_column_pairs
from ignav.errors import IgnavError
from ignav.localize.base import Camera
from ignav.models.column_net import ColumnNet, ColumnNetConfig
from ignav.models.pretrainer import (
    CKPT,
    MANIFEST,
    atomic_save,
    check_out_dir,
    make_pretrain_loggers,
    scene_ranges,
    write_manifest,
)

DEPTH_RANGE = (0.05, 50.0)  # metres: targets are clipped to this before the log
OBJECTIVE = (
    "per column of both images: L1 on log perpendicular wall depth; InfoNCE (both ways) over the "
    "other image's columns for every column correspondence (renderer hit points within match_m)"
)
_TRAJECTORY_KEYS = ("seed", "scenes_per_step", "pairs_per_scene", "lr", "lr_halve_every", "weight_decay",
                    "warmup",
                    "temperature", "match_weight", "net", "pairs", "train_scenes")  # fmt: skip


def camera_of(cfg: DictConfig) -> Camera:
    """The sim's camera (the one the weights are trained for, recorded in the manifest)."""
    s = cfg.sim
    return Camera(int(s.width), int(s.height), float(s.hfov_deg), float(s.camera_height))


def _spec(cfg: DictConfig) -> ColumnPairSpec:
    cam = camera_of(cfg)
    if cam.width != cam.height:
        raise IgnavError("the localiser's pairs need square images: set sim.width == sim.height")
    pairs = OmegaConf.to_container(cfg.pretrain.pairs, resolve=True)
    return ColumnPairSpec(
        image_size=cam.width, hfov_deg=cam.hfov_deg, camera_height=cam.camera_height, **pairs
    )


def _net_config(cfg: DictConfig) -> ColumnNetConfig:
    net = OmegaConf.to_container(cfg.pretrain.net, resolve=True)
    return ColumnNetConfig.from_dict({"image_size": int(cfg.sim.height), **net})


def _fingerprint(cfg: DictConfig) -> dict:
    p = OmegaConf.to_container(cfg.pretrain, resolve=True)
    return {"pretrain": {k: p[k] for k in _TRAJECTORY_KEYS}, "camera": asdict(camera_of(cfg))}


def column_losses(net: ColumnNet, batch, temperature: float) -> dict[str, torch.Tensor]:
    """{"depth" (Laplace negative log likelihood of log depth), "depth_l1", "match", "top1"} of one
    batch of `ColumnPairs` (`top1`: the goal columns with a correspondence whose nearest view column
    by descriptor is the matched one, or a neighbour)."""
    n = len(batch)
    images = torch.from_numpy(np.concatenate([batch.goal_rgb, batch.rgb]))
    log_depth, log_scale, desc = net(images)
    target = torch.from_numpy(np.concatenate([batch.goal_depth, batch.depth])).clamp(*DEPTH_RANGE)
    l1 = (log_depth - target.log()).abs()
    depth = (l1 * torch.exp(-log_scale) + log_scale).mean()
    match = torch.from_numpy(batch.match)  # [N, W]
    w = match.shape[1]
    sim = torch.einsum("niw,njw->nij", desc[:n], desc[n:]) / temperature  # [N, Wg, Wv]
    b_idx, g_idx = torch.nonzero(match >= 0, as_tuple=True)
    if len(b_idx) == 0:
        zero = log_depth.sum() * 0.0
        return {
            "depth": depth,
            "depth_l1": l1.mean().detach(),
            "match": zero,
            "top1": zero.detach(),
        }
    v_idx = match[b_idx, g_idx]
    cols = torch.arange(w)
    near = (cols[None, :] - v_idx[:, None]).abs() == 1  # the match's neighbours: no negatives
    fwd = sim[b_idx, g_idx].masked_fill(near, float("-inf"))  # [M, Wv]
    near_g = (cols[None, :] - g_idx[:, None]).abs() == 1
    rev = sim[b_idx, :, v_idx].masked_fill(near_g, float("-inf"))  # [M, Wg]
    matching = 0.5 * (F.cross_entropy(fwd, v_idx) + F.cross_entropy(rev, g_idx))
    top1 = ((sim[b_idx, g_idx].argmax(1) - v_idx).abs() <= 1).float().mean()
    return {
        "depth": depth,
        "depth_l1": l1.mean().detach(),
        "match": matching,
        "top1": top1.detach(),
    }


def _checkpoint(out_dir: Path, fingerprint: dict) -> dict | None:
    """The checkpoint in `out_dir` (None: none), or IgnavError when another config wrote it."""
    if not (out_dir / CKPT).is_file():
        return None
    state = torch.load(out_dir / CKPT, weights_only=False)
    if state.get("fingerprint") != fingerprint:
        raise IgnavError(
            f"{out_dir / CKPT} is from a training with another config; resume it with that "
            "config, or choose a fresh pretrain.out_dir=<dir>"
        )
    return state


def _lr(p: DictConfig, step: int) -> float:
    # Linear warm-up, then halved every `lr_halve_every` steps: a function of the step alone, so a
    # short rebuild reproduces the start of a long run.
    halvings = step // int(p.lr_halve_every)
    return float(p.lr) * min(1.0, (step + 1) / max(int(p.warmup), 1)) * 0.5**halvings


def heldout(net: ColumnNet, cfg: DictConfig, eval_seeds: list[int]) -> dict:
    """Held-out figures on val-split scenes: depth error and column-match top-1 on column pairs;
    the learned localiser's bearing and confident answers on held-out localiser pairs."""
    from ignav.localize.learned import LearnedConfig, LearnedLocalizer
    from ignav.localize.pairs import PairSpec, concat, scene_pairs
    from ignav.localize.scoring import (
        band_rows,
        choose_confidence_threshold,
        choose_in_view_threshold,
    )
    from ignav.sim.env import load_scene

    e, spec, cam = cfg.pretrain.eval, _spec(cfg), camera_of(cfg)
    net.eval()
    cols = join(
        [
            scene_column_pairs(
                s, int(e.column_pairs), spec, np.random.default_rng([int(e.seed), s])
            )
            for s in eval_seeds
        ]
    )
    with torch.no_grad():
        losses = column_losses(net, cols, float(cfg.pretrain.temperature))
        log_depth, log_scale, desc = net(
            torch.from_numpy(np.concatenate([cols.goal_rgb, cols.rgb]))
        )
    truth = np.concatenate([cols.goal_depth, cols.depth])
    rel = np.abs(np.exp(log_depth.numpy()) - truth) / truth
    kept = np.exp(log_scale.numpy()) <= LearnedConfig().depth_scale_max
    n = len(cols)
    b, g = np.nonzero(cols.match >= 0)
    d = desc.numpy()
    pos = np.abs(d[b, g] - d[n + b, cols.match[b, g]]).mean(1)
    rnd = np.random.default_rng(0).integers(0, cols.match.shape[1], len(b))
    other = np.abs(d[b, g] - d[n + b, rnd]).mean(1)
    metrics = {
        "column_pairs": n,
        "correspondences": len(b),
        "depth_rel_err_median": float(np.median(rel)),
        "depth_within_5pct": float((rel <= 0.05).mean()),
        "depth_l1_log": float(losses["depth_l1"]),
        "depth_kept": float(kept.mean()),
        "depth_rel_err_median_kept": float(np.median(rel[kept])) if kept.any() else math.nan,
        "match_top1": float(losses["top1"]),
        "desc_dist_match_q50": float(np.median(pos)) if len(b) else math.nan,
        "desc_dist_match_q90": float(np.quantile(pos, 0.9)) if len(b) else math.nan,
        "desc_dist_random_q10": float(np.quantile(other, 0.1)) if len(b) else math.nan,
    }
    parts = []
    for s in eval_seeds:
        _, nav = load_scene(f"gridhouse/{s}")
        rng = np.random.default_rng([int(e.seed), s, 1])
        cells = nav.standable_points()
        pick = cells[rng.integers(len(cells), size=int(e.goals_per_scene))]
        goals = [(float(x), float(y), float(rng.uniform(-np.pi, np.pi))) for x, y in pick]
        pspec = PairSpec(
            image_size=cam.width, hfov_deg=cam.hfov_deg, camera_height=cam.camera_height
        )
        parts.append(scene_pairs(s, goals, pspec, int(e.seed)))
    pairs = concat(parts)
    loc = LearnedLocalizer(camera=cam, config=LearnedConfig(), net=net)
    est = loc.estimate(pairs.goal_rgb, pairs.rgb)
    t_view = choose_in_view_threshold(est, pairs.truth)
    t_conf = choose_confidence_threshold(est, pairs.truth)
    rows = {r["band"]: r for r in band_rows(est, pairs.truth, t_view, t_conf)}
    shared, empty = rows["overlap >= 0.25"], rows["overlap 0"]
    metrics.update(
        localize_pairs=len(pairs),
        localize_shared_pairs=shared["n"],
        bearing_mean_shared_deg=shared.get("bearing_mean", math.nan),
        bearing_median_shared_deg=shared.get("bearing_median", math.nan),
        bearing_within_10_shared=shared.get("bearing_within_10", math.nan),
        in_view_auc=rows["all"].get("in_view_auc", math.nan),
        confidence_threshold_on_these=t_conf,
        confident_shared=shared.get("confident", math.nan),
        confident_false_alarm=empty.get("confident", math.nan),
        confident_precision=rows["all"].get("confident_precision", math.nan),
    )
    return metrics


def train_localizer(cfg: DictConfig, command: str) -> dict | None:
    """Run (or resume) the localiser network's training; returns the manifest it wrote, or None
    (after one line saying so) when `out_dir` already holds this training, finished. The app
    checks the settings first (`config_schema.PRETRAIN_LOCALIZER`)."""
    from safetensors.torch import save_file

    p = cfg.pretrain
    out_dir = Path(p.out_dir).expanduser()
    steps = int(p.steps)
    train_range, eval_seeds = scene_ranges(cfg)
    spec, net_cfg = _spec(cfg), _net_config(cfg)
    fingerprint = _fingerprint(cfg)
    manifest_path = out_dir / MANIFEST
    if check_out_dir(out_dir, steps, "training", lambda: _checkpoint(out_dir, fingerprint)):
        return None
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    torch.manual_seed(int(p.seed))
    net = ColumnNet(net_cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=float(p.lr), weight_decay=float(p.weight_decay))
    start, history = 0, []
    state = _checkpoint(out_dir, fingerprint)
    if state is not None:
        net.load_state_dict(state["net"])
        opt.load_state_dict(state["optimizer"])
        start, history = int(state["step"]), list(state["history"])
        print(f"ignav.pretrain: resuming {out_dir} at step {start}")
    out_dir.mkdir(parents=True, exist_ok=True)
    loggers = make_pretrain_loggers(cfg)
    t0, sim_s = time.perf_counter(), 0.0
    temperature, weight = float(p.temperature), float(p.match_weight)
    with tqdm(total=steps, initial=start, desc="localizer", disable=not p.progress) as bar:
        for step in range(start, steps):
            t = time.perf_counter()
            batch = column_batch(
                spec, int(p.seed), step, train_range, int(p.scenes_per_step), int(p.pairs_per_scene)
            )
            sim_s += time.perf_counter() - t
            for group in opt.param_groups:
                group["lr"] = _lr(p, step)
            net.train()
            losses = column_losses(net, batch, temperature)
            loss = losses["depth"] + weight * losses["match"]
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            history.append(loss.item())
            bar.update(1)
            if (step + 1) % int(p.log_every) == 0 or step + 1 == steps:
                figures = {k: v.item() for k, v in losses.items()} | {"loss": loss.item()}
                bar.set_postfix(loss=f"{loss.item():.3f}")
                if not p.progress:
                    print(
                        f"step {step + 1}: " + " ".join(f"{k} {v:.4f}" for k, v in figures.items()),
                        flush=True,
                    )
                for lg in loggers:
                    lg.log_metrics({f"pretrain/{k}": v for k, v in figures.items()}, step=step)
            if (step + 1) % int(p.ckpt_every) == 0 or step + 1 == steps:
                atomic_save(
                    {"step": step + 1, "net": net.state_dict(), "optimizer": opt.state_dict(),
                     "history": history, "fingerprint": fingerprint},
                    out_dir / CKPT,
                )  # fmt: skip
    train_s = time.perf_counter() - t0
    metrics = heldout(net, cfg, eval_seeds)
    for lg in loggers:
        lg.log_metrics({f"heldout/{k}": v for k, v in metrics.items()}, step=steps)
        lg.save()
    state = {k: v.detach().clone().contiguous() for k, v in net.state_dict().items()}
    tmp = out_dir / "model.safetensors.tmp"
    save_file(state, str(tmp))
    os.replace(tmp, out_dir / "model.safetensors")
    (out_dir / "config.json").write_text(json.dumps(net_cfg.to_dict(), indent=2) + "\n")
    manifest = {
        "objective": {
            "description": OBJECTIVE,
            "match_weight": weight,
            "temperature": temperature,
        },
        "network": net_cfg.to_dict(),
        "camera": asdict(camera_of(cfg)),
        "pairs": asdict(spec),
        "steps": steps,
        "seed": int(p.seed),
        "pairs_per_step": int(p.scenes_per_step) * int(p.pairs_per_scene),
        "scenes": {"train_range": list(train_range), "heldout_val": eval_seeds},
    }
    return write_manifest(manifest_path, manifest, metrics, history, command, train_s, sim_s)


def report(cfg: DictConfig, manifest: dict | None) -> None:
    """The app's closing lines: where the weights are, the held-out figures, how to use them
    (nothing when the training had already finished)."""
    if manifest is None:
        return
    m = manifest["heldout_metrics"]
    print(f"\nignav.pretrain finished: {cfg.pretrain.out_dir}")
    print(
        f"  held-out: depth error median {100 * m['depth_rel_err_median']:.1f}%, column match "
        f"top-1 {m['match_top1']:.3f}; bearing on {m['localize_shared_pairs']} pairs sharing >= "
        f"25%: median {m['bearing_median_shared_deg']:.1f} deg, mean "
        f"{m['bearing_mean_shared_deg']:.1f} deg"
    )
    print(f"  use it: localizer=learned localizer.weights={cfg.pretrain.out_dir}")
