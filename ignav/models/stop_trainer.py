"""The stop detector's training loop (`python -m ignav.stop_detector`).

Trains a `StopDetector` (ignav.models.stop_detector) by binary cross-entropy on (observation, goal)
view pairs rendered around goal poses (ignav.data.stop_pairs) in train-split scenes only, its CNN
initialised from `encoder` (by default the GridHouse-pretrained `fused_cnn_gridhouse`) and trained
with the head. Pairs come in chunks: chunk c renders `detector.pairs.scenes_per_chunk` scenes drawn
from (seed, c) in the train range, and its steps take one shuffled pass over them, so the batches
are a pure function of (seed, step) and a resumed run sees exactly what an uninterrupted one would.
A checkpoint is written every `ckpt_every` steps (atomically); rerunning the command resumes it,
and rerunning a finished one with a larger `detector.steps` continues it.
At the end it evaluates on held-out val-split scenes (pairs drawn the same way) and writes the
detector and a manifest (`save_detector`).
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ignav.data.stop_pairs import StopPairConfig, StopPairs, render_stop_pairs, stop_labels
from ignav.errors import IgnavError
from ignav.io import portable_paths
from ignav.models.encoder import build_encoder
from ignav.models.pretrainer import (
    atomic_save,
    holds_other_files,
    make_pretrain_loggers,
    scene_ranges,
)
from ignav.models.stop_detector import DETECTOR_FILE, MANIFEST_FILE, StopDetector, save_detector
from ignav.sim.experts import StopRegion
from ignav.sim.scenes import scene_config

CKPT = "checkpoint.pt"
THRESHOLDS = (0.3, 0.5, 0.7, 0.9)  # held-out figures at each (choose the rollout's on val)
FAR_M = 3.0  # held-out false alarms are counted on pairs at least this far from the goal (m)


def region_of(cfg: DictConfig) -> StopRegion:
    """The STOP region the detector learns (`detector.region`)."""
    r = cfg.detector.region
    region = StopRegion(float(r.radius), float(r.angle_deg))
    if not (region.radius > 0 and 0 <= region.angle_deg <= 180):
        raise IgnavError(
            f"detector.region: radius={region.radius} must be > 0 m and angle_deg="
            f"{region.angle_deg} in [0, 180]"
        )
    return region


def pair_config(cfg: DictConfig) -> StopPairConfig:
    """The pairs of `detector.pairs`, rendered with the simulator's camera (`sim`)."""
    p, sim = cfg.detector.pairs, OmegaConf.to_container(cfg.sim, resolve=True)
    return StopPairConfig(
        goals_per_scene=int(p.goals_per_scene),
        near=int(p.near),
        far=int(p.far),
        near_radius=float(p.near_radius),
        behind=int(p.get("behind", 0)),
        behind_range=tuple(float(v) for v in p.get("behind_range", (0.5, 5.0))),
        room=int(p.get("room", 0)),
        lookalike=int(p.get("lookalike", 0)),
        image_size=int(sim.get("width", 128)),
        hfov_deg=float(sim.get("hfov_deg", 90.0)),
        camera_height=float(sim.get("camera_height", 1.25)),
        scene=scene_config(sim),
    )


class ChunkedPairs:
    """Batches of the train pairs: chunk c holds `scenes` scenes drawn from (seed, c)."""

    def __init__(self, cfg: StopPairConfig, seed_range, scenes: int, batch_size: int, seed: int):
        if scenes < 1 or batch_size < 1:
            raise IgnavError("detector.pairs.scenes_per_chunk and detector.batch_size must be >= 1")
        self.cfg, (self.lo, self.hi) = cfg, (int(seed_range[0]), int(seed_range[1]))
        self.scenes, self.batch_size, self.seed = int(scenes), int(batch_size), int(seed)
        self.steps_per_chunk = self.scenes * cfg.per_scene // self.batch_size
        if self.steps_per_chunk < 1:
            raise IgnavError(
                f"a chunk of {self.scenes} scenes holds {self.scenes * cfg.per_scene} pairs, fewer "
                f"than one batch of {self.batch_size}; raise detector.pairs.scenes_per_chunk"
            )
        # The chunk in hand: (chunk, region, its pairs, their shuffled order, their labels).
        self._held: tuple[int, StopRegion, StopPairs, np.ndarray, np.ndarray] | None = None
        self.render_s = 0.0

    def scenes_of(self, chunk: int) -> list[int]:
        rng = np.random.default_rng([self.seed, 7727, int(chunk)])
        return [int(s) for s in rng.integers(self.lo, self.hi, size=self.scenes)]

    def scenes_until(self, steps: int) -> list[int]:
        """Every scene seed the chunks of steps [0, steps) hold (sorted, unique)."""
        last = (max(steps, 1) - 1) // self.steps_per_chunk
        return sorted({s for c in range(last + 1) for s in self.scenes_of(c)})

    def _chunk(self, chunk: int, region: StopRegion) -> tuple[StopPairs, np.ndarray, np.ndarray]:
        """Chunk `chunk`'s pairs, their shuffled order and labels (rendered once per chunk)."""
        if self._held is None or self._held[:2] != (chunk, region):
            t = time.perf_counter()
            seeds = self.scenes_of(chunk)
            pairs = StopPairs.concat(
                [render_stop_pairs(s, self.cfg, self.seed * 1_000_003 + chunk) for s in seeds]
            )
            order = np.random.default_rng([self.seed, 104723, int(chunk)]).permutation(len(pairs))
            labels = stop_labels(pairs, region).astype(np.float32)
            self._held = (chunk, region, pairs, order, labels)
            self.render_s += time.perf_counter() - t
        return self._held[2:]

    def batch(self, step: int, region: StopRegion):
        """(obs, goals, labels) of `step`: uint8 images [B,H,W,3] each and float labels [B]."""
        pairs, order, labels = self._chunk(step // self.steps_per_chunk, region)
        k = step % self.steps_per_chunk
        idx = order[k * self.batch_size : (k + 1) * self.batch_size]
        return (
            torch.from_numpy(pairs.obs[idx]),
            torch.from_numpy(pairs.goals[pairs.goal_index[idx]]),
            torch.from_numpy(labels[idx]),
        )


def heldout_metrics(prob: np.ndarray, pairs: StopPairs, region: StopRegion, success_m: float):
    """Held-out figures of probabilities `prob` [N] on `pairs`: average precision, and at each of
    THRESHOLDS the precision, recall and F1, the share of firings where a STOP would succeed
    (within `success_m`, any heading) and the false-alarm rate on pairs at least FAR_M from the
    goal."""
    y = stop_labels(pairs, region)
    out: dict[str, float] = {"pairs": float(len(y)), "positives": float(y.sum())}
    order = np.argsort(-prob, kind="stable")
    hits = np.cumsum(y[order])
    precision_at = hits / np.arange(1, len(y) + 1)
    out["average_precision"] = float((precision_at * y[order]).sum() / max(y.sum(), 1))
    far = pairs.distance >= FAR_M
    for t in THRESHOLDS:
        fire = prob >= t
        tp = float((fire & y).sum())
        p, r = tp / max(fire.sum(), 1), tp / max(y.sum(), 1)
        tag = f"@{t:g}"
        out["precision" + tag], out["recall" + tag] = p, r
        out["f1" + tag] = 2 * p * r / (p + r) if p + r else 0.0
        out["success_precision" + tag] = float(
            (fire & (pairs.distance < success_m)).sum() / max(fire.sum(), 1)
        )
        out["far_false_alarm" + tag] = float((fire & far).sum() / max(far.sum(), 1))
    return out


def _fingerprint(cfg: DictConfig, legacy: bool = False) -> dict:
    """What a checkpoint must have been trained with to be continued: paths under the data root
    relative to it (`legacy`: as absolute paths, as checkpoints from before hold them)."""
    keep = OmegaConf.to_container(cfg.detector, resolve=True)
    # `steps` is left out: the learning rate is flat after warmup and the batches are a pure
    # function of (seed, step), so a finished run raised to more steps goes on exactly.
    for k in ("out_dir", "progress", "log_every", "ckpt_every", "name", "steps"):
        keep.pop(k, None)
    if not keep.get("pairs", {}).get("lookalike"):  # runs from before the option fingerprint alike
        keep.get("pairs", {}).pop("lookalike", None)
    fingerprint = {
        "detector": keep,
        "encoder": OmegaConf.to_container(cfg.encoder, resolve=True),
        "sim": OmegaConf.to_container(cfg.sim, resolve=True),
    }
    return fingerprint if legacy else portable_paths(fingerprint, str(cfg.paths.root_dir))


def _build(cfg: DictConfig) -> StopDetector:
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(cfg.detector.seed))
        encoder = build_encoder(cfg.encoder)
        detector = StopDetector(encoder, int(cfg.detector.hidden))
    if not getattr(encoder, "trainable", False):
        raise IgnavError("the stop detector trains its CNN: set encoder.trainable=true")
    return detector


def _set_lr(opt, cfg: DictConfig, step: int) -> None:
    scale = min(1.0, (step + 1) / max(int(cfg.detector.warmup), 1))
    for group, base in zip(
        opt.param_groups, (cfg.detector.lr, cfg.detector.encoder_lr), strict=True
    ):
        group["lr"] = float(base) * scale


def _saved_fingerprint(ckpt: Path, state: dict | None = None) -> dict:
    """The fingerprint a checkpoint was trained with (`state`: its contents, when loaded)."""
    state = torch.load(ckpt, weights_only=False) if state is None else state
    saved = state.get("fingerprint") or {}
    saved.get("detector", {}).pop("steps", None)  # checkpoints of older runs kept it
    return saved


def train_detector(cfg: DictConfig, command: str) -> dict | None:
    """Run (or resume) the configured training; returns the manifest it wrote, or None (after one
    line saying so) when `out_dir` already holds this detector, trained."""
    d = cfg.detector
    out_dir = Path(d.out_dir).expanduser()
    steps = int(d.steps)
    if steps < 1:
        raise IgnavError(f"detector.steps={steps}; must be >= 1")
    region = region_of(cfg)
    train_range, eval_seeds = scene_ranges(cfg, section="detector")
    fingerprint = _fingerprint(cfg)
    ours = (fingerprint, _fingerprint(cfg, legacy=True))  # a checkpoint of this training
    ckpt = out_dir / CKPT
    if (out_dir / MANIFEST_FILE).is_file() and (out_dir / DETECTOR_FILE).is_file():
        done = json.loads((out_dir / MANIFEST_FILE).read_text()).get("steps", 0)
        if done == steps and ckpt.is_file() and _saved_fingerprint(ckpt) in ours:
            done_line = f"{out_dir} already holds this trained stop detector ({done} steps)"
            print(f"ignav.stop_detector: {done_line}; nothing to do")
            return None
        if done >= steps or not ckpt.is_file():
            raise IgnavError(
                f"{out_dir} already holds a trained stop detector ({done} steps); choose a fresh "
                "detector.out_dir=<dir>"
                + (", or raise detector.steps to continue it" if ckpt.is_file() else "")
            )
    mine = {CKPT, MANIFEST_FILE, DETECTOR_FILE, ".hydra", "csv", "stop_detector.log"}
    if holds_other_files(out_dir, mine):
        raise IgnavError(f"detector.out_dir={out_dir} holds other files; choose a fresh directory")
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    pcfg = pair_config(cfg)
    chunks = ChunkedPairs(
        pcfg, train_range, int(d.pairs.scenes_per_chunk), int(d.batch_size), int(d.seed)
    )
    detector = _build(cfg)
    opt = torch.optim.AdamW(
        [
            {"params": list(detector.head.parameters()), "lr": float(d.lr)},
            {"params": list(detector.encoder.model.parameters()), "lr": float(d.encoder_lr)},
        ],
        weight_decay=float(d.weight_decay),
    )
    start, history, runs = 0, [], []
    if ckpt.is_file():
        state = torch.load(ckpt, weights_only=False)
        if _saved_fingerprint(ckpt, state) not in ours:
            raise IgnavError(
                f"{ckpt} is from a training with another config; resume it with that config, or "
                "choose a fresh detector.out_dir=<dir>"
            )
        detector.load_state_dict(state["detector"])
        opt.load_state_dict(state["optimizer"])
        start, history = int(state["step"]), list(state["history"])
        runs = list(state.get("runs", []))
        if start > steps:
            raise IgnavError(
                f"{ckpt} is at step {start}, past detector.steps={steps}; ask for at least "
                f"detector.steps={start}, or choose a fresh detector.out_dir=<dir>"
            )
        print(f"ignav.stop_detector: resuming {out_dir} at step {start}")
    out_dir.mkdir(parents=True, exist_ok=True)
    loggers = make_pretrain_loggers(cfg)
    runs.append({"command": command, "from_step": start, "steps": steps})  # steps: asked for
    detector.train()
    t0 = time.perf_counter()
    with tqdm(total=steps, initial=start, desc="stop detector", disable=not d.progress) as bar:
        for step in range(start, steps):
            obs, goals, y = chunks.batch(step, region)
            _set_lr(opt, cfg, step)
            loss = F.binary_cross_entropy_with_logits(detector(obs, goals), y)
            if not torch.isfinite(loss):
                raise IgnavError(
                    "stop detector loss became nan/inf; lower detector.lr / encoder_lr"
                )
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(detector.parameters(), 1.0)
            opt.step()
            history.append(loss.item())
            bar.update(1)
            if (step + 1) % int(d.log_every) == 0 or step + 1 == steps:
                bar.set_postfix(loss=f"{np.mean(history[-int(d.log_every) :]):.3f}")
                for lg in loggers:
                    lg.log_metrics({"detector/loss": history[-1]}, step=step)
            if (step + 1) % int(d.ckpt_every) == 0 or step + 1 == steps:
                atomic_save(
                    {
                        "step": step + 1,
                        "detector": detector.state_dict(),
                        "optimizer": opt.state_dict(),
                        "history": history,
                        "runs": runs,
                        "fingerprint": fingerprint,
                    },
                    ckpt,
                )
    train_s = time.perf_counter() - t0
    heldout = StopPairs.concat([render_stop_pairs(s, pcfg, int(d.eval.seed)) for s in eval_seeds])
    prob = detector.prob(
        torch.from_numpy(heldout.obs), torch.from_numpy(heldout.goals[heldout.goal_index])
    ).numpy()
    success_m = float(cfg.sim.get("success_distance", 1.0))
    metrics = heldout_metrics(prob, heldout, region, success_m)
    for lg in loggers:
        lg.log_metrics({f"heldout/{k}": v for k, v in metrics.items()}, step=steps)
        lg.save()
    manifest = {
        "objective": (
            "binary cross-entropy on (observation, goal) view pairs around goal poses: inside the "
            f"STOP region (geodesic < {region.radius} m, heading within {region.angle_deg} deg of "
            "the goal's)"
        ),
        "region": {"radius": region.radius, "angle_deg": region.angle_deg},
        "init": {
            "encoder": str(cfg.encoder.name),
            "weights": str(cfg.encoder.get("weights")) if cfg.encoder.get("pretrained") else None,
        },
        "pairs": {**OmegaConf.to_container(d.pairs, resolve=True), "image_size": pcfg.image_size},
        "steps": steps,
        "batch_size": int(d.batch_size),
        "scenes": {
            "train_range": list(train_range),
            "train_seen": chunks.scenes_until(steps),
            "heldout_val": eval_seeds,
        },
        "heldout_metrics": metrics,
        "final_loss": float(np.mean(history[-100:])) if history else math.nan,
        "command": command,
        "runs": runs,  # every invocation that trained it (a resumed or continued run adds one)
        "seconds_this_run": {"train": train_s, "render": chunks.render_s},
        "versions": {"torch": torch.__version__, "python": platform.python_version()},
    }
    save_detector(detector, out_dir, manifest)  # the checkpoint stays: more steps continue it
    return json.loads((out_dir / MANIFEST_FILE).read_text())
