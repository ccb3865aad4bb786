"""TrajectoryDataModule: windows of cached encoder features from `${data.dir}/{train,val,test}.zarr`.

Cached features are small (N x D float16, a few MB for the quickstart) so each split's whole array is
loaded into memory once in `setup`; a batch is then one vectorised gather (see `windows.py`). The
store refuses a missing or mismatched feature cache and names the command that builds it. With
`source="images"` batches carry raw frames instead, for the module to encode on the fly (end-to-end
training with `encoder.trainable=true`, and the `ignav.bench train` comparison): read from the store
per batch, or, with `image_size` set, every frame and goal of a split read once, resized (bilinear,
antialiased, as the encoders resize) to image_size x image_size and held in memory as uint8.
With `inputs` (the model's `model.inputs`, names of ignav.task.STEP_INPUTS) batches also carry
`step_inputs` [B, T, E], computed by ignav.sim.step_inputs from the store's frame poses, collisions
and goal poses. With `goal_distance=True` (set by ignav.training when the model has a goal-distance
head) batches also carry each step's geodesic distance to the goal (`goal_distance`), computed from
the scenes and cached in `distance_cache_dir`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader

from ignav.data.distances import goal_distances
from ignav.data.features_cache import load_features
from ignav.data.goal_view import goal_in_view_frames, goal_overlap_frames
from ignav.data.store import TrajectoryStore
from ignav.data.windows import (
    WindowDataset,
    WindowSampler,
    check_windows_per_trajectory,
    passthrough,
)
from ignav.errors import IgnavError
from ignav.sim.step_inputs import (
    CAMERA_INPUTS,
    IN_VIEW_INPUTS,
    bearing_noise_radians,
    check_step_inputs,
    frame_step_inputs,
    turn_goal_bearing,
)
from ignav.task import DIFFICULTIES, PATH_TYPES, SPLITS


def _codes(values: np.ndarray, names: Sequence[str], what: str) -> np.ndarray:
    unknown = sorted(set(values.tolist()) - set(names))
    if unknown:
        raise IgnavError(f"store has unknown {what} {unknown}; expected {list(names)}")
    return np.array([names.index(v) for v in values.tolist()], dtype=np.int64)


def _check_filter(values: Sequence[str] | None, names: Sequence[str], key: str) -> list[str]:
    values = list(names if values is None else values)
    bad = [v for v in values if v not in names]
    if bad or not values:
        raise IgnavError(f"datamodule.{key}={values}: choose a non-empty subset of {list(names)}")
    return values


class TrajectoryDataModule(L.LightningDataModule):
    """Serves train (random-start) and val/test (all non-overlapping) windows of T steps.

    Args:
        dir: dataset directory holding {train,val,test}.zarr.
        encoder_key: feature cache key of the configured encoder (FrozenEncoder.key).
        context_length: window length T.
        batch_size: windows per batch.
        path_types: keep only these path types (None: all).
        difficulties: keep only these difficulties (None: all).
        num_workers: DataLoader workers (0 is fastest for in-memory features).
        seed: seed of the per-epoch random window starts.
        source: "features" (cached) or "images" (raw frames, encoded by the module).
        image_size: with source="images", hold the split's images in memory at this size (None:
            read full-size frames from the store per batch).
        inputs: per-step extra policy inputs (ignav.task.STEP_INPUTS names; ignav.training passes
            the model's `inputs`), served as `step_inputs` [B, T, E].
        goal_distance: batches carry `goal_distance` [B,T] (ignav.data.distances).
        distance_cache_dir: where those distances are cached (None: recomputed every run).
        windows_per_trajectory: random training windows per trajectory per epoch: an integer >= 1
            (1, the default: the paper's one window) or "proportional" (ceil(num_steps / T) each,
            so long trajectories, e.g. DAgger rounds, are seen in proportion to their length).
        bearing_noise_deg: std (degrees) of a fixed Gaussian error per frame on the goal's bearing
            in a goal input (ignav.sim.step_inputs.BEARING_PAIRS; every split; 0: exact).
            Rollouts take theirs from `eval.bearing_noise_deg`.
        frame_bits: {input: {split: bool [N]}}: the bits of a one-bit input (`goal_in_view` or
            `goal_overlap`) for every frame of each split's store, given by the caller instead of
            the simulator's: `datamodule.in_view_probe`'s bits, an in-view probe on the frames'
            cached features (`ignav.training.probe_frame_bits`), so a policy trains on what its
            camera's detector says (rollouts: `eval.in_view_probe`).
        camera_rows: {split: {input: float32 [N, width]}}: the rows of the camera inputs
            (`goal_estimate`, `goal_tracked`; the simulator never computes them) for every frame
            of each split's store, from a goal localiser (`ignav.training.camera_input_frames`).
    """

    def __init__(
        self,
        dir: str,
        encoder_key: str,
        context_length: int = 8,
        batch_size: int = 16,
        path_types: Sequence[str] | None = None,
        difficulties: Sequence[str] | None = None,
        num_workers: int = 0,
        seed: int = 0,
        source: str = "features",
        image_size: int | None = None,
        inputs: Sequence[str] = (),
        goal_distance: bool = False,
        distance_cache_dir: str | None = None,
        windows_per_trajectory: int | str = 1,
        bearing_noise_deg: float = 0.0,
        frame_bits: dict | None = None,
        camera_rows: dict | None = None,
    ):
        super().__init__()
        try:
            self.windows_per_trajectory = check_windows_per_trajectory(windows_per_trajectory)
        except ValueError as err:
            raise IgnavError(f"datamodule.{err}") from None
        self.inputs = check_step_inputs(list(inputs or []))
        self.bearing_noise = bearing_noise_radians(
            bearing_noise_deg,
            self.inputs,
            "datamodule.bearing_noise_deg",
            "add model.inputs=[goal_pose_in_view] (or another) or leave datamodule.bearing_noise_deg=0",
        )
        self.goal_distance, self.distance_cache_dir = bool(goal_distance), distance_cache_dir
        if source not in ("features", "images"):
            raise IgnavError(f"datamodule.source={source!r}: choose 'features' or 'images'")
        self.frame_bits = dict(frame_bits or {})
        self.camera_rows = dict(camera_rows or {})
        if context_length < 1 or batch_size < 1:
            raise IgnavError("datamodule.context_length and datamodule.batch_size must be >= 1")
        self.dir, self.encoder_key = Path(dir), encoder_key
        self.T, self.batch_size, self.num_workers = context_length, batch_size, num_workers
        self.path_types = _check_filter(path_types, PATH_TYPES, "path_types")
        self.difficulties = _check_filter(difficulties, DIFFICULTIES, "difficulties")
        self.seed, self.source = seed, source
        if image_size is not None and int(image_size) < 1:
            raise IgnavError(f"datamodule.image_size={image_size}: give a size >= 1 or null")
        self.image_size = None if image_size is None else int(image_size)
        self.datasets: dict[str, WindowDataset] = {}

    def store_path(self, split: str) -> Path:
        """Where the split's store lives."""
        return self.dir / f"{split}.zarr"

    def setup(self, stage: str | None = None) -> None:
        """Load the splits this stage needs (features fully into memory)."""
        need = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",)}.get(stage, SPLITS)
        for split in need:
            self.dataset(split)

    def dataset(self, split: str) -> WindowDataset:
        """The split's windows, loaded on first use and kept."""
        if split not in self.datasets:
            self.datasets[split] = self._load(split)
        return self.datasets[split]

    def _load(self, split: str) -> WindowDataset:
        path = self.store_path(split)
        if not path.exists():
            raise IgnavError(
                f"no {split} store at {path}; build it with `python -m ignav.collect "
                f"data={self.dir.name}` (or run `python -m ignav.train` with build_data=true)"
            )
        store = TrajectoryStore.open(path)
        ep = store.episodes
        path_type = _codes(ep["path_type"], PATH_TYPES, "path_type")
        difficulty = _codes(ep["difficulty"], DIFFICULTIES, "difficulty")
        keep_pt = [PATH_TYPES.index(p) for p in self.path_types]
        keep_d = [DIFFICULTIES.index(d) for d in self.difficulties]
        sel = np.flatnonzero(np.isin(path_type, keep_pt) & np.isin(difficulty, keep_d))
        if sel.size == 0:
            raise IgnavError(
                f"{path}: no episodes left after filtering path_types={self.path_types}, "
                f"difficulties={self.difficulties}"
            )
        episodes = {
            "frame_start": ep["frame_start"][sel],
            "num_steps": ep["num_steps"][sel],
            "path_type": path_type[sel],
            "difficulty": difficulty[sel],
        }
        actions = torch.from_numpy(
            store.read_frames("action", 0, store.num_frames).astype(np.int64)
        )
        labels = torch.from_numpy(
            store.read_frames("expert_action", 0, store.num_frames).astype(np.int64)
        )
        features = None if self.source == "images" else load_features(store, self.encoder_key)
        extra = self._step_inputs(store, split) if self.inputs else None
        dist = None
        if self.goal_distance:
            dist = torch.from_numpy(goal_distances(store, self.distance_cache_dir))
        if self.source == "images":
            return WindowDataset(
                None,
                None,
                actions,
                labels,
                episodes,
                sel,
                self.T,
                images=self._images(store),
                step_inputs=extra,
                distances=dist,
            )
        frames, goals = features
        return WindowDataset(
            torch.from_numpy(frames),
            torch.from_numpy(goals),
            actions,
            labels,
            episodes,
            sel,
            self.T,
            step_inputs=extra,
            distances=dist,
        )

    def _step_inputs(self, store: TrajectoryStore, split: str) -> torch.Tensor:
        """Per-frame extra inputs [N, E] of `self.inputs` from the store's poses and collisions
        (a one-bit input's bits from `frame_bits` where given); with `bearing_noise_deg`, each
        frame's goal bearing moved by one fixed Gaussian draw (seeded by the seed and the split),
        as from an imperfect goal locator."""
        n = store.num_frames
        episode = store.read_frames("episode_index", 0, n)
        values = frame_step_inputs(
            self.inputs,
            store.read_frames("position", 0, n),
            store.read_frames("heading", 0, n),
            store.read_frames("collided", 0, n),
            episode,
            store.read_goals("position", slice(None)),
            store.read_goals("heading", slice(None)),
            self._bits(store, split, "goal_in_view", goal_in_view_frames)
            if set(IN_VIEW_INPUTS) & set(self.inputs)
            else None,
            self._bits(store, split, "goal_overlap", goal_overlap_frames)
            if "goal_overlap" in self.inputs
            else None,
            self._camera_rows(store, split),
        )
        if self.bearing_noise:
            rng = np.random.default_rng([self.seed, SPLITS.index(split), 0x6E6F6973])
            values = turn_goal_bearing(values, self.inputs, rng.normal(0.0, self.bearing_noise, n))
        return torch.from_numpy(values)

    def _camera_rows(self, store, split: str) -> dict | None:
        """{input: [N, width]}: the caller's `camera_rows[split]` for the camera inputs, checked
        against the store (None when the inputs hold none)."""
        names = [n for n in self.inputs if n in CAMERA_INPUTS]
        if not names:
            return None
        rows = self.camera_rows.get(split) or {}
        for name in names:
            got = rows.get(name)
            if got is None or len(got) != store.num_frames:
                raise IgnavError(
                    f"inputs=[{name}]: {'no' if got is None else len(got)} localiser rows for the "
                    f"{store.num_frames} frames of {self.store_path(split)}; build the datamodule "
                    "through ignav.training.make_datamodule (it computes them with model.localizer)"
                )
        return rows

    def _bits(self, store, split: str, name: str, simulator) -> np.ndarray:
        """[N]: each frame's values behind input `name`'s bit: `simulator(store)` (in-view bits or
        view overlaps), or the caller's `frame_bits[name][split]`."""
        if name not in self.frame_bits:
            return simulator(store)
        bits = self.frame_bits[name].get(split)
        if bits is None or len(bits) != store.num_frames:
            got = "none" if bits is None else f"{len(bits)}"
            raise IgnavError(
                f"frame_bits[{name!r}][{split!r}]: {got} bits for the {store.num_frames} frames of "
                f"{self.store_path(split)}"
            )
        return np.asarray(bits)

    def label_counts(self, split: str) -> np.ndarray:
        """How often each expert action is the target over the split's (filtered) steps [4]."""
        ds = self.dataset(split)
        idx = np.concatenate(
            [np.arange(s, s + n) for s, n in zip(ds.frame_start.tolist(), ds.num_steps.tolist())]
        )
        return np.bincount(ds.labels[idx].numpy(), minlength=4)

    def constant_baseline(self) -> float:
        """Test accuracy of always predicting the train split's most frequent expert action."""
        majority = int(np.argmax(self.label_counts("train")))
        test = self.label_counts("test")
        return float(test[majority] / test.sum())

    def _loader(self, split: str, mode: str) -> DataLoader:
        ds = self.datasets[split]
        sampler = WindowSampler(
            ds.num_steps.numpy(),
            self.T,
            mode=mode,
            seed=self.seed,
            windows_per_trajectory=self.windows_per_trajectory,
        )
        return DataLoader(
            ds,
            batch_size=self.batch_size,
            sampler=sampler,
            collate_fn=passthrough,
            num_workers=self.num_workers,
            # Draw worker base seeds from a private generator, not the global RNG: a resumed run
            # must see the same global RNG stream (dropout) as an uninterrupted one.
            generator=torch.Generator().manual_seed(self.seed),
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", "random")

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", "sequential")

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", "sequential")

    def _images(self, store: TrajectoryStore):
        if self.image_size is None:
            return _ImageReader(store)
        return _MemoryImages(store, self.image_size)


class _MemoryImages:
    """Every frame and goal image of a store, resized once and held in memory (uint8)."""

    BLOCK = 1024  # frames read and resized at a time

    def __init__(self, store: TrajectoryStore, size: int):
        def load(read, n: int) -> torch.Tensor:
            out = torch.empty((n, size, size, 3), dtype=torch.uint8)
            for lo in range(0, n, self.BLOCK):
                hi = min(lo + self.BLOCK, n)
                out[lo:hi] = resize_uint8(torch.from_numpy(read(lo, hi)), size)
            return out

        self.frames = load(lambda lo, hi: store.read_frames("rgb", lo, hi), store.num_frames)
        self.goals = load(lambda lo, hi: store.read_goals("rgb", slice(lo, hi)), store.num_episodes)

    def __call__(
        self, frame: torch.Tensor, goal: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.frames[frame], self.goals[goal]


def resize_uint8(images: torch.Tensor, size: int) -> torch.Tensor:
    """uint8 [N,H,W,3] -> uint8 [N,size,size,3], bilinear with antialiasing, rounded."""
    if tuple(images.shape[1:3]) == (size, size):
        return images
    x = images.permute(0, 3, 1, 2).float()
    x = F.interpolate(x, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
    return x.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).contiguous()


class _ImageReader:
    """(frame index [B,T], goal index [B]) -> raw uint8 frames and goal images from a store."""

    def __init__(self, store: TrajectoryStore):
        self.store = store

    def __call__(
        self, frame: torch.Tensor, goal: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        rows = []
        for f in frame.numpy():
            lo, hi = int(f.min()), int(f.max()) + 1  # a window is one contiguous range
            rows.append(self.store.read_frames("rgb", lo, hi)[f - lo])
        obs = torch.from_numpy(np.stack(rows))  # [B, T, H, W, 3]
        goals = torch.from_numpy(self.store.read_goals("rgb", goal.numpy()))  # [B, H, W, 3]
        return obs, goals
