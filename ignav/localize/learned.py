"""`localizer=learned`: the geometric localiser's rigid fit on a trained network's per-column analysis.

`ColumnNet` (`ignav.models.column_net`, trained by `python -m ignav.pretrain +experiment=localizer`
on the renderer's free per-column depth and column correspondences) gives, for every image column,
the wall's depth and a descriptor that stays the same for the same surface across views and
distances. From them this module builds the per-column analysis that
`ignav.localize.geometric.analyse_image` builds from wall edges (points, wall directions, rare
columns; no floor samples), then runs the same proposals, dense verification, refinement and scores
(`geometric.fit_batch`, `geometric.estimate_from_stats`), with descriptor thresholds of its own.
Nothing here assumes GridHouse's wall height: what carries over to other scenes is the network.

torch is imported only when a `LearnedLocalizer` is built (`import ignav.localize` stays torch-free).
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from ignav.errors import IgnavError
from ignav.localize.base import Camera, GoalEstimate, check_images
from ignav.localize.geometric import (
    FitConfig,
    column_geometry,
    estimate_from_stats,
    fit_batch,
    rare_codes,
)

SHIPPED = "ignav:localizers/column_net_gridhouse"  # ignav:<path> = a directory under ignav/assets/
WEIGHT_FILES = ("model.safetensors", "config.json", "manifest.json")
PRECISIONS = ("float32", "bfloat16")


@dataclass(frozen=True)
class LearnedConfig(FitConfig):
    """Settings of the learned localiser: `FitConfig`'s (its own descriptor thresholds and two
    candidates per goal column, chosen on val-split pairs: two give the same bearing errors and
    confident coverage there as three, in two thirds of the fit's time; no floor check: the
    network gives no floor samples; the in-view score is `FitConfig`'s logistic model, its weights
    fitted on the same 2,880 train-scene pairs as the geometric localiser's by
    `python -m ignav.analysis.localize_weights localizer=learned`: in-view AUC on val 0.753 ->
    0.854 against the verified share; a preview of every proposal on every 8th column, whose best
    8, and best 8 elsewhere, are verified in full: the same bearing errors, in-view AUC and
    confident answers on val and held-out train-scene pairs in about half the fit's time), plus

    depth_scale_max: columns whose predicted error scale of log depth exceeds this get no depth
        (as the geometric localiser's columns with no wall edge).
    weights: the directory holding model.safetensors, config.json and manifest.json (`ignav:<path>`
        names one shipped under ignav/assets/).
    batch: images through the network at once (8: each layer's output is small enough to stay
        in the CPU's caches and for the allocator to reuse, not map afresh each time; faster
        than 86 at once, with the same numbers).
    threads: the network's batches and the rigid fit's pairs are spread over this many threads
        (torch's own threads apart: `torch.set_num_threads`); the same numbers.
    precision: the network's arithmetic on the CPU: "float32", or "bfloat16" (torch's CPU
        autocast: about twice as fast where the CPU has bfloat16 instructions; its answers differ
        slightly from float32's and may differ between CPU kinds).
    """

    candidates: int = 2
    match_max: float = 0.15
    verify_max: float = 0.12
    floor_weight: float = 0.0
    preview_step: int = 8
    preview_keep: int = 8
    # fitted on 2,880 train-scene pairs (a test checks it); the floor term is 0 without a floor check
    in_view_weights: tuple = (
        -0.2586, -0.9565, -1.9329, 1.9847, 0.0000, -3.1095, -0.0769, 0.6663, -0.6981,
    )  # fmt: skip
    depth_scale_max: float = 0.1
    weights: str = SHIPPED
    batch: int = 8
    precision: str = "float32"
    threads: int = 1
    # settings that change how fast, not what it answers (tests check the same numbers): left out
    # of a localiser's cache key (`ignav.localize.cache.localizer_settings`)
    SPEED_ONLY: ClassVar[tuple[str, ...]] = ("batch", "threads")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.precision not in PRECISIONS:
            raise IgnavError(
                f"localizer.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}"
            )
        v = self.depth_scale_max
        if not (isinstance(v, int | float) and not isinstance(v, bool) and v > 0):
            raise IgnavError(f"localizer.depth_scale_max must be a number > 0, got {v!r}")
        if not (isinstance(self.batch, int) and self.batch >= 1):
            raise IgnavError(f"localizer.batch must be an integer >= 1, got {self.batch!r}")
        t = self.threads
        if not (isinstance(t, int) and not isinstance(t, bool) and t >= 1):
            raise IgnavError(f"localizer.threads must be an integer >= 1, got {t!r}")


def weights_dir(weights: str) -> Path:
    """The weights directory `weights` names, or IgnavError when it lacks one of `WEIGHT_FILES`."""
    from ignav.models.encoder import resolve_weights

    path = Path(resolve_weights(str(weights))).expanduser()
    missing = [f for f in WEIGHT_FILES if not (path / f).is_file()]
    if missing:
        raise IgnavError(
            f"localizer.weights={weights}: {path} holds no {', '.join(missing)}; train one with "
            "`python -m ignav.pretrain +experiment=localizer` and pass its pretrain.out_dir"
        )
    return path


def load_column_net(weights: str, camera: Camera):
    """(ColumnNet in eval mode, its manifest) from a weights directory trained for `camera`;
    IgnavError when the directory is incomplete or its manifest's camera is another one."""
    from safetensors.torch import load_file

    from ignav.models.column_net import ColumnNet, ColumnNetConfig

    path = weights_dir(weights)
    manifest = json.loads((path / "manifest.json").read_text())
    theirs = manifest.get("camera")
    if theirs != asdict(camera):
        raise IgnavError(
            f"localizer.weights={weights} were trained for the camera {theirs}, but the "
            f"localiser's camera is {asdict(camera)}; train weights for this camera "
            "(python -m ignav.pretrain +experiment=localizer with the same sim.*)"
        )
    net = ColumnNet(ColumnNetConfig.from_dict(json.loads((path / "config.json").read_text())))
    net.load_state_dict(load_file(str(path / "model.safetensors")))
    net.eval()
    return net, manifest


def analyses(
    log_depth: np.ndarray,
    desc: np.ndarray,
    images: np.ndarray,
    camera: Camera,
    cfg: FitConfig,
    log_scale: np.ndarray | None = None,
    scale_max: float = np.inf,
):
    """Per image, the tuple `geometric.analyse_image` returns, from the network's outputs
    (log depth [N, W], descriptors [N, W, D], log error scale [N, W]: columns above `scale_max`
    get no depth): depth, points, wall directions, descriptors, no floor samples, the image, rare
    codes (`rare_codes`, by colour)."""
    out = []
    no_pts, no_col = np.zeros((0, 2)), np.zeros((0, 3))
    depths = np.exp(np.asarray(log_depth, np.float64))  # the whole batch at once: the same numbers
    if log_scale is not None:
        depths[np.exp(log_scale) > scale_max] = np.nan
    descs = np.ascontiguousarray(desc, np.float64)
    for k in range(len(images)):
        depth, d = depths[k], descs[k]
        pts, tang = column_geometry(depth, camera.focal)
        rare = rare_codes(depth, d, cfg.verify_max, cfg.rare_max)
        out.append((depth, pts, tang, d, no_pts, no_col, images[k], rare))
    return out


@dataclass
class LearnedLocalizer:
    """Goal localiser from a trained `ColumnNet` and the geometric rigid fit (module docstring)."""

    camera: Camera = field(default_factory=Camera)
    config: LearnedConfig = field(default_factory=LearnedConfig)
    name: str = "learned"
    net: object = None  # a ColumnNet already in memory (training's held-out figures); else loaded

    def __post_init__(self) -> None:
        if self.net is None:
            self.net, self.manifest = load_column_net(self.config.weights, self.camera)
        else:
            self.manifest = {}

    def network(self, images: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(log depth [N, W], log error scale [N, W], descriptors [N, W, D]) of uint8 images
        [N, H, W, 3], `batch` images a call (spread over `threads` threads)."""
        import torch

        bf16 = self.config.precision == "bfloat16"

        def run(part: np.ndarray):
            # inference and autocast modes belong to the calling thread
            with torch.inference_mode(), torch.autocast("cpu", torch.bfloat16, enabled=bf16):
                return self.net(torch.from_numpy(part))

        n, threads = self.config.batch, self.config.threads
        parts = [images[k : k + n] for k in range(0, len(images), n)]
        if threads > 1 and len(parts) > 1:
            with ThreadPoolExecutor(threads) as pool:
                outs = list(pool.map(run, parts))
        else:
            outs = [run(part) for part in parts]
        return tuple(np.concatenate([o[i].float().numpy() for o in outs]) for i in range(3))

    def analyse(self, images: np.ndarray) -> list:
        """The analyses (`analyses`) of uint8 images [N, H, W, 3]."""
        log_depth, log_scale, desc = self.network(images)
        return analyses(
            log_depth, desc, images, self.camera, self.config, log_scale,
            self.config.depth_scale_max,
        )  # fmt: skip

    def estimate(self, goal_rgb: np.ndarray, rgb: np.ndarray) -> GoalEstimate:
        goal_rgb, rgb = check_images(self.camera, goal_rgb, rgb)
        return self.scores(self.statistics(goal_rgb, rgb))

    def statistics(self, goal_rgb: np.ndarray, rgb: np.ndarray) -> np.ndarray:
        """float64 [B, len(geometric.STATS)] of every pair (checked uint8 batches); each run of
        one repeated goal image goes through the network once."""
        first = [0] + [
            b for b in range(1, len(rgb)) if not np.array_equal(goal_rgb[b], goal_rgb[b - 1])
        ]
        an = self.analyse(np.concatenate([goal_rgb[first], rgb]))
        goal_of = np.cumsum(np.isin(np.arange(len(rgb)), first)) - 1
        goals = [an[i] for i in goal_of]
        return fit_batch(goals, an[len(first) :], self.camera, self.config, self.config.threads)

    def scores(self, stats: np.ndarray) -> GoalEstimate:
        return estimate_from_stats(stats, self.config, self.camera.width)
