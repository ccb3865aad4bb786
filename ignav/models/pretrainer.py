"""The pretraining loop: train an encoder + pair head on GridHouse view pairs.

Per-image encoders (`tiny`, DINOv2) train with the siamese `PairHead` and the retrieval term;
goal-fused ones (`fused_cnn`) see each (observation, goal) pair as one input and train with
`FusedPairHead` (ignav.models.pretrain).

`pretrain(cfg, command)` trains for `pretrain.steps` steps on pairs from train-range scenes only
(`ignav.data.pairs`), checkpoints to `<out_dir>/checkpoint.pt` every `ckpt_every` steps (written to
a temporary file, then renamed) and resumes from it when it exists and matches the config, then
evaluates on held-out val-range scenes and writes Hugging Face `save_pretrained` weights plus
`manifest.json` (written last: its presence marks a finished pretraining). The sampler's batches
are pure functions of (seed, step) and the model runs in fp32 without dropout, so a resumed run
follows the same trajectory as an uninterrupted one.
"""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from tqdm import tqdm

from ignav.data.pairs import ROLES, Bank, PairConfig, PairSampler, build_bank
from ignav.errors import IgnavError
from ignav.io import portable_paths
from ignav.models.encoder import FrozenEncoder, build_encoder
from ignav.models.pretrain import (
    LOSS_WEIGHTS,
    OUTPUTS,
    FusedPairHead,
    PairHead,
    pair_losses,
    pair_metrics,
    retrieval_loss,
    retrieval_top1,
    total_loss,
)
from ignav.sim.scenes import scene_config

log = logging.getLogger(__name__)
CKPT = "checkpoint.pt"
MANIFEST = "manifest.json"
REPRODUCE_STEPS = 10  # the manifest keeps the first losses, so a rebuild can be checked cheaply
# Config keys that shape the training trajectory (a checkpoint only resumes under the same ones).
_TRAJECTORY_KEYS = (
    "seed",
    "render_size",
    "places",
    "slots",
    "refresh_every",
    "batch_size",
    "retrieval",
    "lr",
    "encoder_lr",
    "weight_decay",
    "warmup",
    "head_hidden",
    "freeze_encoder",
    "train_scenes",
)


def scene_ranges(cfg: DictConfig, section: str = "pretrain") -> tuple[tuple[int, int], list[int]]:
    """(train seed range [lo, hi), held-out eval seeds) of `cfg[section]` (its `train_scenes` and
    `eval.scenes`; `detector` for the stop detector); the range must stay in the train split.

    The train split owns the seeds from data.scenes.train.seed_start up to the first val/test
    seed_start above it (the datasets' collect draws scenes from the same ranges).
    """
    p, scenes = cfg[section], cfg.data.scenes
    lo = int(p.train_scenes.seed_start)
    hi = lo + int(p.train_scenes.count)
    start = int(scenes.train.seed_start)
    limit = min(
        (int(scenes[s].seed_start) for s in ("val", "test") if int(scenes[s].seed_start) > start),
        default=10**18,
    )
    if not (start <= lo < hi <= limit):
        raise IgnavError(
            f"{section}.train_scenes [{lo}, {hi}) leaves the train split's scene seeds "
            f"[{start}, {limit}) (data.scenes); training never uses val/test scenes: set "
            f"{section}.train_scenes.seed_start >= {start} and seed_start + count <= {limit}"
        )
    v0 = int(scenes.val.seed_start)
    return (lo, hi), [v0 + k for k in range(int(p.eval.scenes))]


def _fingerprint(cfg: DictConfig, legacy: bool = False) -> dict:
    """What a checkpoint must have been trained with to be resumed: paths under the data root
    relative to it (`legacy`: as absolute paths, as checkpoints from before hold them)."""
    p = OmegaConf.to_container(cfg.pretrain, resolve=True)
    keys = {k: p[k] for k in _TRAJECTORY_KEYS}
    if p.get("visible_share"):  # 0 (the default) adds no key: older checkpoints keep resuming
        keys["visible_share"] = p["visible_share"]
    fingerprint = {
        "pretrain": keys,
        "encoder": OmegaConf.to_container(cfg.encoder, resolve=True),
    }
    return fingerprint if legacy else portable_paths(fingerprint, str(cfg.paths.root_dir))


def pretrain_pair_config(cfg: DictConfig) -> PairConfig:
    """The view-pair settings of a pretraining config (`pretrain.*` and its `sim`)."""
    sim = OmegaConf.to_container(cfg.sim, resolve=True)
    return PairConfig(
        image_size=int(cfg.pretrain.render_size),
        places=int(cfg.pretrain.places),
        success_radius=float(sim.get("success_distance", 1.0)),
        hfov_deg=float(sim.get("hfov_deg", 90.0)),
        camera_height=float(sim.get("camera_height", 1.25)),
        scene=scene_config(sim),
    )


def build_pretrain_model(cfg: DictConfig) -> tuple[FrozenEncoder, PairHead | FusedPairHead]:
    """The encoder and pair head a pretraining config describes."""
    enc_cfg = OmegaConf.create(OmegaConf.to_container(cfg.encoder, resolve=True))
    with open_dict(enc_cfg):
        enc_cfg.dtype = "fp32"  # trained in fp32 (saved weights are fp32 too)
    if int(cfg.pretrain.render_size) < int(enc_cfg.image_size):
        raise IgnavError(
            f"pretrain.render_size={cfg.pretrain.render_size} is smaller than "
            f"encoder.image_size={enc_cfg.image_size}; render at least at the encoder's size"
        )
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(cfg.pretrain.seed))
        encoder = build_encoder(enc_cfg)
        fused = getattr(encoder, "goal_fused", False)
        head = (FusedPairHead if fused else PairHead)(encoder.dim, int(cfg.pretrain.head_hidden))
    encoder.model.requires_grad_(not bool(cfg.pretrain.freeze_encoder))
    return encoder, head


def _optimizer(cfg: DictConfig, encoder: FrozenEncoder, head: PairHead) -> torch.optim.Optimizer:
    p = cfg.pretrain
    groups = [{"params": list(head.parameters()), "lr": float(p.lr)}]
    if not p.freeze_encoder:
        groups.append({"params": list(encoder.model.parameters()), "lr": float(p.encoder_lr)})
    return torch.optim.AdamW(groups, weight_decay=float(p.weight_decay))


def _set_lr(opt: torch.optim.Optimizer, cfg: DictConfig, step: int) -> None:
    # Linear warm-up, then constant: the first steps do not depend on the total step count, so a
    # short rebuild reproduces the start of a long run.
    scale = min(1.0, (step + 1) / max(int(cfg.pretrain.warmup), 1))
    bases = [float(cfg.pretrain.lr), float(cfg.pretrain.encoder_lr)]
    for group, base in zip(opt.param_groups, bases, strict=False):
        group["lr"] = base * scale


def _encode(encoder: FrozenEncoder, images: np.ndarray, grad: bool) -> torch.Tensor:
    with torch.set_grad_enabled(grad):
        return encoder.features(torch.from_numpy(images))


def pair_outputs(encoder, head, images: np.ndarray, obs, goal, grad: bool):
    """Head outputs for (obs[i], goal[i]) pairs of `images` (and the per-image features, or None
    for a goal-fused encoder, which encodes each pair as one input)."""
    if getattr(encoder, "goal_fused", False):
        x = torch.from_numpy(images)
        with torch.set_grad_enabled(grad):
            return head(encoder.features(x[obs], x[goal])), None
    feats = _encode(encoder, images, grad)
    return head(feats[obs], feats[goal]), feats


def train_step(encoder, head, opt, batch, train_encoder: bool) -> dict[str, float]:
    """One optimisation step on a Batch; returns the losses as floats."""
    t = {k: torch.from_numpy(v) for k, v in batch.targets.items()}
    out, feats = pair_outputs(encoder, head, batch.images, batch.obs, batch.goal, train_encoder)
    losses = pair_losses(out, t)
    if feats is not None:
        losses["retrieval"] = retrieval_loss(feats[batch.twin], feats[batch.twin_goal])
    loss = total_loss(losses)
    if not torch.isfinite(loss):
        raise IgnavError("pretraining loss became nan/inf; lower pretrain.lr / encoder_lr")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_([p for g in opt.param_groups for p in g["params"]], 1.0)
    opt.step()
    return {"loss": loss.item(), **{k: v.item() for k, v in losses.items()}}


@torch.no_grad()
def evaluate(encoder: FrozenEncoder, head, banks: list[Bank]) -> dict[str, float]:
    """Held-out metrics over every (view, goal) pair of `banks`, and place retrieval across them
    for a per-image encoder (a goal-fused one embeds no single image, so it has no retrieval)."""
    outs: dict[str, list[np.ndarray]] = {k: [] for k in OUTPUTS}
    targets: dict[str, list[np.ndarray]] = {}
    queries, gallery, truth = [], [], []
    for bank in banks:
        v, g = np.nonzero(bank.category >= 0)
        out, feats = pair_outputs(encoder, head, bank.images, v, bank.goals[g], False)
        for k in OUTPUTS:
            outs[k].append(out[k].numpy())
        for k, arr in bank.targets.items():
            targets.setdefault(k, []).append(arr[v, g])
        if feats is not None:
            twins = np.flatnonzero(bank.roles == ROLES.index("twin"))
            truth.append(bank.place[twins].astype(np.int64) + sum(len(q) for q in gallery))
            queries.append(feats[twins].numpy())
            gallery.append(feats[bank.goals].numpy())
    metrics = pair_metrics(
        {k: np.concatenate(v) for k, v in outs.items()},
        {k: np.concatenate(v) for k, v in targets.items()},
    )
    if queries:
        metrics["retrieval_top1"] = retrieval_top1(
            np.concatenate(queries), np.concatenate(gallery), np.concatenate(truth)
        )
        metrics["retrieval_gallery"] = float(sum(len(g) for g in gallery))
    return metrics


def atomic_save(obj, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _load_checkpoint(out_dir: Path, fingerprint: dict, legacy: dict | None = None) -> dict | None:
    path = out_dir / CKPT
    if not path.is_file():
        return None
    state = torch.load(path, weights_only=False)
    if state.get("fingerprint") not in (fingerprint, legacy or fingerprint):
        raise IgnavError(
            f"{path} is from a pretraining with another config; resume it with that config, or "
            "choose a fresh pretrain.out_dir=<dir>"
        )
    return state


def make_pretrain_loggers(cfg: DictConfig) -> list:
    """The configured loggers (`logger`), instantiated."""
    import hydra

    return [
        hydra.utils.instantiate(lcfg)
        for lcfg in (cfg.get("logger") or {}).values()
        if "_target_" in lcfg
    ]


def holds_other_files(out_dir: Path, mine: set[str]) -> bool:
    """Whether `out_dir` exists and holds a file whose name is not in `mine` (a trainer's own)."""
    return out_dir.is_dir() and any(p.name not in mine for p in out_dir.iterdir())


def write_manifest(
    path: Path, manifest: dict, metrics: dict, history: list, command: str, train_s, sim_s
) -> dict:
    """Write a finished training's manifest.json (last, so it marks the run finished): its own
    fields, then what every ignav training records: held-out figures, the first losses (which a
    rebuild must reproduce), the final loss, the command, the seconds and the versions."""
    manifest = {
        **manifest,
        "heldout_metrics": metrics,
        "first_losses": history[:REPRODUCE_STEPS],
        "final_loss": history[-1] if history else math.nan,
        "command": command,
        "seconds_this_run": {"train": train_s, "sim": sim_s},
        "versions": {"torch": torch.__version__, "python": platform.python_version()},
    }
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def check_out_dir(out_dir: Path, steps: int, what: str, load_state) -> bool:
    """True (after one line saying so) when `out_dir` already holds this run of `what`, finished
    after `steps` steps; IgnavError when it holds a finished run of as many steps or more that is
    not this one (`load_state()` refuses another config's checkpoint), or files of its own."""
    manifest_path = out_dir / MANIFEST
    if manifest_path.is_file():
        done = int(json.loads(manifest_path.read_text()).get("steps", 0))
        if done >= steps:
            state = load_state()
            if done == steps and state is not None and int(state["step"]) == steps:
                print(f"ignav.pretrain: {out_dir} already holds this finished {what} ({done} steps); nothing to do")  # fmt: skip
                return True
            raise IgnavError(
                f"{out_dir} already holds a finished {what} ({done} steps); choose a fresh "
                "pretrain.out_dir=<dir>, or raise pretrain.steps to continue it"
            )
    mine = {CKPT, MANIFEST, "config.json", "model.safetensors", ".hydra", "csv", "pretrain.log"}
    if holds_other_files(out_dir, mine) and not (out_dir / CKPT).is_file():
        raise IgnavError(
            f"pretrain.out_dir={out_dir} exists and holds other files; choose a fresh directory"
        )
    return False


def pretrain(cfg: DictConfig, command: str) -> dict | None:
    """Run (or resume) the configured pretraining; returns the manifest it wrote, or None (after
    one line saying so) when `out_dir` already holds this pretraining, finished."""
    p = cfg.pretrain
    out_dir = Path(p.out_dir).expanduser()
    steps = int(p.steps)
    if steps < 1:
        raise IgnavError(f"pretrain.steps={steps}; must be >= 1")
    train_range, eval_seeds = scene_ranges(cfg)
    fingerprint, legacy = _fingerprint(cfg), _fingerprint(cfg, legacy=True)
    manifest_path = out_dir / MANIFEST
    if check_out_dir(
        out_dir, steps, "pretraining", lambda: _load_checkpoint(out_dir, fingerprint, legacy)
    ):
        return None
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    encoder, head = build_pretrain_model(cfg)
    opt = _optimizer(cfg, encoder, head)
    state = _load_checkpoint(out_dir, fingerprint, legacy)
    start, history = 0, []
    if state is not None:
        encoder.model.load_state_dict(state["encoder"])
        head.load_state_dict(state["head"])
        opt.load_state_dict(state["optimizer"])
        start, history = int(state["step"]), list(state["history"])
        print(f"ignav.pretrain: resuming {out_dir} at step {start}")
    sampler = PairSampler(  # checks its settings: a refused one leaves no out_dir behind
        pretrain_pair_config(cfg),
        train_range,
        slots=int(p.slots),
        refresh_every=int(p.refresh_every),
        batch_size=int(p.batch_size),
        retrieval=int(p.retrieval),
        seed=int(p.seed),
        visible_share=float(p.get("visible_share", 0.0)),
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    loggers = make_pretrain_loggers(cfg)
    train_encoder = not bool(p.freeze_encoder)
    t0, sim_s = time.perf_counter(), 0.0
    log_every, ckpt_every = int(p.log_every), int(p.ckpt_every)
    with tqdm(total=steps, initial=start, desc="pretrain", disable=not p.progress) as bar:
        for step in range(start, steps):
            t = time.perf_counter()
            batch = sampler.batch(step)
            sim_s += time.perf_counter() - t
            _set_lr(opt, cfg, step)
            losses = train_step(encoder, head, opt, batch, train_encoder)
            history.append(losses["loss"])
            bar.update(1)
            if (step + 1) % log_every == 0 or step + 1 == steps:
                bar.set_postfix(loss=f"{losses['loss']:.3f}")
                for lg in loggers:
                    lg.log_metrics({f"pretrain/{k}": v for k, v in losses.items()}, step=step)
            if (step + 1) % ckpt_every == 0 or step + 1 == steps:
                atomic_save(
                    {
                        "step": step + 1,
                        "encoder": encoder.model.state_dict(),
                        "head": head.state_dict(),
                        "optimizer": opt.state_dict(),
                        "history": history,
                        "fingerprint": fingerprint,
                    },
                    out_dir / CKPT,
                )
    train_s = time.perf_counter() - t0
    eval_cfg = pretrain_pair_config(cfg)
    banks = [build_bank(s, eval_cfg, rng_seed=int(p.eval.seed)) for s in eval_seeds]
    metrics = evaluate(encoder, head, banks)
    for lg in loggers:
        lg.log_metrics({f"heldout/{k}": v for k, v in metrics.items()}, step=steps)
        lg.save()
    encoder.save_pretrained(out_dir)
    fused = getattr(encoder, "goal_fused", False)
    targets = (
        "the goal's pose in the observation's frame (dx, dy, bearing, dheading), log geodesic "
        "distance, STOP (geodesic <= success radius) and goal in view"
    )
    manifest = {
        "objective": {
            "description": (
                f"head on the goal-fused encoding of each (observation, goal) pair predicting {targets}"
                if fused
                else "siamese head on two per-image embeddings (the encoder's recipe features) "
                f"predicting {targets}; InfoNCE between a place's twin and goal views"
            ),
            "loss_weights": {
                k: v for k, v in LOSS_WEIGHTS.items() if k != "retrieval" or not fused
            },
            "encoder_trained": train_encoder,
        },
        "encoder": (
            {"name": str(cfg.encoder.name), "goal_fused": True, **encoder.arch}
            if fused
            else {
                "name": str(cfg.encoder.name),
                "hf_config": OmegaConf.to_container(cfg.encoder.hf_config, resolve=True),
                "recipe": encoder.recipe,
            }
        ),
        "image_size": encoder.image_size,
        "render_size": int(p.render_size),
        "steps": steps,
        "batch_size": int(p.batch_size),
        "visible_share": float(p.get("visible_share", 0.0)),
        "scenes": {
            "train_range": list(train_range),
            "train_seen": sampler.scenes_until(steps),
            "heldout_val": eval_seeds,
        },
    }
    return write_manifest(manifest_path, manifest, metrics, history, command, train_s, sim_s)
