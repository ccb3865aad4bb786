"""The zarr trajectory store: its writer and a validating chunked reader (one store or a folder of shards).

Layout, one zarr v3 group per store:

    attrs     format, version, image_size, complete (written last), num_episodes, num_frames,
              data_name, split, shard {index, count, group?}, command (how to rebuild it), sim, expert, seed
    episodes/ episode_id, scene_id, path_type, difficulty (variable-length UTF-8 strings, read back as
              numpy str arrays), geodesic_distance, euclidean_distance, num_steps, frame_start,
              expert_success, expert_spl, expert_path_length, start_position [E,2], start_heading
    frames/   rgb [N,S,S,3] u8, action i8 (the action taken), expert_action i8 (the expert's label in
              that state; differs from `action` only where exploration noise was injected), position
              [N,2] f32 (pose *before* acting, i.e. where `rgb` was seen), heading f32 (radians),
              collided bool (the action was blocked), reward f32 (for the action), episode_index i32
    goals/    rgb [E,S,S,3] u8, position [E,2] f32, heading [E] f32
    features/<key>/ the feature cache of one encoder (ignav.data.features_cache)

Every chunk is written, even all-fill ones (`write_empty_chunks`), so the reader can detect missing
chunk files at open time instead of silently reading zeros.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from ignav.errors import IgnavError
from ignav.task import SPLITS

STORE_FORMAT = "ignav-trajectories"
STORE_VERSION = 1
FRAMES_CHUNK = 32  # ~1.5 MB of 128x128 rgb: small enough that a random window decodes little

# name -> (dtype, trailing shape); "image" is replaced by (S, S, 3).
EPISODE_COLUMNS: dict[str, tuple[Any, tuple]] = {
    "episode_id": (str, ()),
    "scene_id": (str, ()),
    "path_type": (str, ()),
    "difficulty": (str, ()),
    "geodesic_distance": (np.float32, ()),
    "euclidean_distance": (np.float32, ()),
    "num_steps": (np.int32, ()),
    "frame_start": (np.int64, ()),
    "expert_success": (np.bool_, ()),
    "expert_spl": (np.float32, ()),
    "expert_path_length": (np.float32, ()),
    "start_position": (np.float32, (2,)),
    "start_heading": (np.float32, ()),
}
FRAME_FIELDS: dict[str, tuple[Any, tuple]] = {
    "rgb": (np.uint8, "image"),
    "action": (np.int8, ()),
    "expert_action": (np.int8, ()),
    "position": (np.float32, (2,)),
    "heading": (np.float32, ()),
    "collided": (np.bool_, ()),
    "reward": (np.float32, ()),
    "episode_index": (np.int32, ()),
}
GOAL_FIELDS: dict[str, tuple[Any, tuple]] = {
    "rgb": (np.uint8, "image"),
    "position": (np.float32, (2,)),
    "heading": (np.float32, ()),
}
# Columns the writer derives itself so they are always consistent with the frame layout.
_DERIVED_EPISODE = ("frame_start",)
_DERIVED_FRAME = ("episode_index",)


def _trailing(shape: tuple | str, image_size: int) -> tuple:
    return (image_size, image_size, 3) if shape == "image" else shape


def _chunk_rows(trailing: tuple, group: str) -> int:
    if group == "episodes":
        return 4096
    return FRAMES_CHUNK if len(trailing) == 3 else 8192  # images small, scalars large


def _is_store(path: Path) -> bool:
    return (path / "zarr.json").is_file()


def _guess_command(path: Path) -> str:
    """The collect command that most likely builds `path` (from its name and folder)."""
    split = path.name.removesuffix(".zarr")
    split = split if split in SPLITS else "<split>"
    return f"python -m ignav.collect data={path.parent.name} split={split}"


def _store_command(attrs: dict, path: Path) -> str:
    return attrs.get("command") or _guess_command(path)


def rebuild_error(problem: str, command: str, verb: str = "rebuild it with") -> IgnavError:
    """The one message for an unusable store: what is wrong, then the command that fixes it."""
    return IgnavError(f"{problem}; {verb} `{command}`")


def _open_group(path: Path, mode: str) -> zarr.Group:
    try:
        return zarr.open_group(str(path), mode=mode)
    except Exception as err:  # zarr raises several types for unreadable metadata
        raise rebuild_error(
            f"{path} is not a readable zarr store ({type(err).__name__}: {err})",
            _guess_command(path),
        ) from err


class TrajectoryStoreWriter:
    """Append episodes (with their frames and goals) to a new store, then mark it complete."""

    def __init__(self, path: str | os.PathLike, image_size: int, attrs: dict | None = None):
        self.path = Path(path)
        self.image_size = int(image_size)
        self.root = zarr.open_group(str(self.path), mode="w")
        base = {"format": STORE_FORMAT, "version": STORE_VERSION, "image_size": self.image_size}
        self.root.attrs.update({**(attrs or {}), **base, "complete": False})
        self.arrays: dict[str, zarr.Array] = {}
        for group, fields in (
            ("episodes", EPISODE_COLUMNS),
            ("frames", FRAME_FIELDS),
            ("goals", GOAL_FIELDS),
        ):
            g = self.root.create_group(group)
            for name, (dtype, shape) in fields.items():
                trailing = _trailing(shape, self.image_size)
                self.arrays[f"{group}/{name}"] = g.create_array(
                    name,
                    shape=(0, *trailing),
                    dtype=dtype,
                    chunks=(_chunk_rows(trailing, group), *trailing),
                    config={"write_empty_chunks": True},
                )
        self.num_episodes = 0
        self.num_frames = 0

    def append(
        self,
        episodes: dict[str, np.ndarray],
        frames: dict[str, np.ndarray],
        goals: dict[str, np.ndarray],
    ) -> None:
        """Append E episodes: their columns, their concatenated frames (in order) and goals."""
        num_steps = np.asarray(episodes["num_steps"], dtype=np.int64)
        e, n = len(num_steps), int(num_steps.sum())
        episodes = dict(episodes)
        frames = dict(frames)
        episodes["frame_start"] = self.num_frames + np.concatenate([[0], np.cumsum(num_steps)[:-1]])
        frames["episode_index"] = np.repeat(np.arange(e) + self.num_episodes, num_steps)
        for group, data, fields, rows in (
            ("episodes", episodes, EPISODE_COLUMNS, e),
            ("frames", frames, FRAME_FIELDS, n),
            ("goals", goals, GOAL_FIELDS, e),
        ):
            missing = set(fields) - set(data)
            extra = set(data) - set(fields)
            if missing or extra:
                raise ValueError(f"{group}: missing {sorted(missing)}, unknown {sorted(extra)}")
            for name, (dtype, shape) in fields.items():
                value = np.asarray(data[name], dtype=dtype)
                expected = (rows, *_trailing(shape, self.image_size))
                if value.shape != expected:
                    raise ValueError(f"{group}/{name}: shape {value.shape}, expected {expected}")
                if rows:
                    self.arrays[f"{group}/{name}"].append(value, axis=0)
        self.num_episodes += e
        self.num_frames += n

    def finalize(self) -> None:
        """Record the counts and set the complete marker (last, so a reader never sees a partial)."""
        self.root.attrs.update({"num_episodes": self.num_episodes, "num_frames": self.num_frames})
        self.root.attrs["complete"] = True


class _Shard:
    """One validated zarr store inside a TrajectoryStore."""

    def __init__(self, path: Path, image_size: int | None, check_arrays: bool = True):
        self.path = path
        if not path.exists():
            raise rebuild_error(f"no trajectory store at {path}", _guess_command(path), "build it with")
        if not _is_store(path):
            raise rebuild_error(
                f"{path} is not a trajectory store (no zarr.json)", _guess_command(path)
            )
        self.root = _open_group(path, "r")
        self.attrs = dict(self.root.attrs)
        cmd = _store_command(self.attrs, path)
        if self.attrs.get("format") != STORE_FORMAT:
            raise rebuild_error(
                f"{path} is not an ignav trajectory store (format={self.attrs.get('format')!r})",
                cmd,
                "build one with",
            )
        if self.attrs.get("version") != STORE_VERSION:
            raise rebuild_error(
                f"{path} has store version {self.attrs.get('version')!r} but this ignav reads "
                f"version {STORE_VERSION}",
                cmd,
            )
        if self.attrs.get("complete") is not True:
            raise rebuild_error(f"{path} is incomplete (an interrupted write)", cmd, "rerun")
        self.image_size = int(self.attrs["image_size"])
        if image_size is not None and self.image_size != int(image_size):
            raise IgnavError(
                f"{path} holds {self.image_size}x{self.image_size} images but "
                f"{image_size}x{image_size} are configured; rebuild it with `{cmd}` "
                f"(it uses data.image_size) or set data.image_size={self.image_size}"
            )
        self.num_episodes = int(self.attrs["num_episodes"])
        self.num_frames = int(self.attrs["num_frames"])
        self.arrays: dict[str, zarr.Array] = {}
        layout = (
            ("episodes", EPISODE_COLUMNS, self.num_episodes),
            ("frames", FRAME_FIELDS, self.num_frames),
            ("goals", GOAL_FIELDS, self.num_episodes),
        )
        for group, fields, rows in layout if check_arrays else ():
            for name, (_, shape) in fields.items():
                key = f"{group}/{name}"
                self.arrays[key] = self._checked_array(
                    key, (rows, *_trailing(shape, self.image_size)), cmd
                )

    def _checked_array(self, key: str, shape: tuple, cmd: str) -> zarr.Array:
        try:
            arr = self.root[key]
        except KeyError:
            raise rebuild_error(f"{self.path} is truncated: {key} is missing", cmd) from None
        if tuple(arr.shape) != shape:
            raise rebuild_error(
                f"{self.path} is corrupted: {key} has shape {tuple(arr.shape)}, expected {shape}",
                cmd,
            )
        if arr.nchunks_initialized != arr.nchunks:
            raise rebuild_error(
                f"{self.path} is truncated: {key} has {arr.nchunks_initialized} of {arr.nchunks} "
                "chunks",
                cmd,
            )
        return arr

    def read_any(self, key: str, shape: tuple) -> np.ndarray:
        """Read a whole array outside the fixed layout (the feature cache), checked like the rest."""
        self.arrays[key] = self._checked_array(key, shape, _store_command(self.attrs, self.path))
        return self.read(key, slice(None))

    def read(self, key: str, selection: Any, orthogonal: bool = False) -> np.ndarray:
        """Read a selection (a slice, or integer rows with `orthogonal`) of one array."""
        try:
            if orthogonal:
                return self.arrays[key].get_orthogonal_selection(selection)
            return self.arrays[key][selection]
        except IgnavError:
            raise
        except Exception as err:  # a chunk that fails to decode means the files were damaged
            raise rebuild_error(
                f"{self.path} is corrupted: reading {key} failed ({type(err).__name__}: {err})",
                _store_command(self.attrs, self.path),
            ) from err


class TrajectoryStore:
    """Read-only view of one store, or of a folder of shard stores as one dataset."""

    def __init__(self, path: Path, shards: list[_Shard]):
        self.path = path
        self.shards = shards
        self.image_size = shards[0].image_size
        self._frame_offsets = np.cumsum([0] + [s.num_frames for s in shards])
        self._episode_offsets = np.cumsum([0] + [s.num_episodes for s in shards])
        self.num_frames = int(self._frame_offsets[-1])
        self.num_episodes = int(self._episode_offsets[-1])
        self._episodes: dict[str, np.ndarray] | None = None

    @classmethod
    def open(cls, path: str | os.PathLike, image_size: int | None = None) -> TrajectoryStore:
        """Open and validate a `*.zarr` store or a folder of shard stores (IgnavError if unusable)."""
        path = Path(path)
        if not path.exists():
            raise rebuild_error(f"no trajectory store at {path}", _guess_command(path), "build it with")
        if _is_store(path):
            return cls(path, [_Shard(path, image_size)])
        if not path.is_dir():
            raise rebuild_error(
                f"{path} is not a trajectory store", _guess_command(path), "build one with"
            )
        # Temp siblings of unfinished shard writes are dot-prefixed, so they are never picked up.
        candidates = sorted(p for p in path.iterdir() if p.name.endswith(".zarr") and p.is_dir())
        if not candidates:
            raise rebuild_error(
                f"{path} is neither a trajectory store nor a folder of shard stores",
                _guess_command(path),
                "build it with",
            )
        splits = [p for p in candidates if p.stem in SPLITS]
        if splits and len(splits) == len(candidates):
            names = ", ".join(p.name for p in splits)
            raise IgnavError(
                f"{path} is a dataset folder holding the stores {names}, not a store: give one of "
                f"them (e.g. store={splits[0]}) or the split (split={splits[0].stem})"
            )
        shards = [_Shard(p, image_size) for p in candidates]
        _check_shard_set(path, shards)
        return cls(path, shards)

    @property
    def attrs(self) -> dict:
        """Attributes of the (first) store; shard-specific fields describe that shard."""
        return dict(self.shards[0].attrs)

    @property
    def episodes(self) -> dict[str, np.ndarray]:
        """All episode columns (small; read once and cached); strings come back as numpy str."""
        if self._episodes is None:
            cols: dict[str, list[np.ndarray]] = {name: [] for name in EPISODE_COLUMNS}
            for shard, f_off in zip(self.shards, self._frame_offsets):
                for name in EPISODE_COLUMNS:
                    value = shard.read(f"episodes/{name}", slice(None))
                    if name == "frame_start":
                        value = value + f_off
                    cols[name].append(value)
            self._episodes = {}
            for name, (dtype, _) in EPISODE_COLUMNS.items():
                value = np.concatenate(cols[name])
                # zarr returns numpy StringDType; callers get plain fixed-width str arrays.
                self._episodes[name] = (
                    np.asarray(value.tolist(), dtype=np.str_) if dtype is str else value
                )
        return self._episodes

    def _pieces(self, offsets: np.ndarray, start: int, stop: int):
        """Yield (shard, local_start, local_stop) covering the global range [start, stop)."""
        for i, shard in enumerate(self.shards):
            lo, hi = max(start, offsets[i]), min(stop, offsets[i + 1])
            if lo < hi:
                yield shard, int(lo - offsets[i]), int(hi - offsets[i])

    def _read_range(self, group: str, field: str, start: int, stop: int, total: int) -> np.ndarray:
        fields = FRAME_FIELDS if group == "frames" else GOAL_FIELDS
        if field not in fields:
            raise KeyError(f"unknown {group} field {field!r}; have {sorted(fields)}")
        if not 0 <= start <= stop <= total:
            raise IndexError(f"{group} range [{start}, {stop}) outside [0, {total})")
        offsets = self._frame_offsets if group == "frames" else self._episode_offsets
        parts = []
        for shard, lo, hi in self._pieces(offsets, start, stop):
            value = shard.read(f"{group}/{field}", slice(lo, hi))
            if field == "episode_index":
                value = value + self._episode_offsets[self.shards.index(shard)].astype(np.int32)
            parts.append(value)
        if not parts:
            dtype, shape = fields[field]
            return np.zeros((0, *_trailing(shape, self.image_size)), dtype=dtype)
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def read_frames(self, field: str, start: int, stop: int) -> np.ndarray:
        """Frames [start, stop) of one field, read chunk by chunk (never the whole store)."""
        return self._read_range("frames", field, start, stop, self.num_frames)

    def read_goals(self, field: str, indices: slice | Sequence[int] | np.ndarray) -> np.ndarray:
        """Goal field for a slice or an array of episode indices."""
        if isinstance(indices, slice):
            start, stop, step = indices.indices(self.num_episodes)
            return self._read_range("goals", field, start, stop, self.num_episodes)[::step]
        idx = np.asarray(indices, dtype=np.int64)
        if idx.size == 0:
            return self._read_range("goals", field, 0, 0, self.num_episodes)
        if idx.min() < 0 or idx.max() >= self.num_episodes:
            raise IndexError(f"goal indices outside [0, {self.num_episodes})")
        return self._gather("goals", field, idx, self._episode_offsets)

    def read_frames_at(self, field: str, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        """Frames at arbitrary indices (any order, repeats allowed), decoding only their chunks."""
        idx = np.asarray(indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_frames):
            raise IndexError(f"frame indices outside [0, {self.num_frames})")
        if field not in FRAME_FIELDS:
            raise KeyError(f"unknown frames field {field!r}; have {sorted(FRAME_FIELDS)}")
        return self._gather("frames", field, idx, self._frame_offsets)

    def _gather(self, group: str, field: str, idx: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Rows `idx` of one field across shards: each needed chunk is decoded once."""
        if idx.size == 0:
            return self._read_range(group, field, 0, 0, 0)
        unique, inverse = np.unique(idx, return_inverse=True)
        parts = []
        for i, shard in enumerate(self.shards):
            lo, hi = np.searchsorted(unique, [offsets[i], offsets[i + 1]])
            if lo < hi:
                local = unique[lo:hi] - offsets[i]
                value = shard.read(f"{group}/{field}", local, orthogonal=True)
                if field == "episode_index":
                    value = value + self._episode_offsets[i].astype(np.int32)
                parts.append(value)
        return np.concatenate(parts)[inverse]

    def read_episode(self, index: int, fields: Sequence[str] = ("rgb", "action")) -> dict:
        """Frames of one episode for the requested fields."""
        start = int(self.episodes["frame_start"][index])
        stop = start + int(self.episodes["num_steps"][index])
        return {f: self.read_frames(f, start, stop) for f in fields}


def _check_shard_set(path: Path, shards: list[_Shard]) -> None:
    """Each collection's shards are present and counted once, and all are compatible.

    A folder may hold several collections when their shards name a `shard.group` (DAgger appends
    each round as its own group beside the expert store, which has none); each group is checked
    on its own.
    """
    groups: dict = {}
    for s in shards:
        groups.setdefault(s.attrs.get("shard", {}).get("group"), []).append(s)
    for members in groups.values():
        _check_collection(path, members)
    sizes = {s.image_size for s in shards}
    if len(sizes) > 1:
        raise IgnavError(f"{path} mixes image sizes {sizes}; rebuild the shards with one size")


def _check_collection(path: Path, shards: list[_Shard]) -> None:
    """All shards of one collection are present and counted once."""
    counts = {s.attrs.get("shard", {}).get("count") for s in shards}
    if len(counts) != 1 or None in counts:
        raise IgnavError(
            f"{path} mixes stores from different collections (shard counts {counts}); "
            "keep one collection per folder"
        )
    (count,) = counts
    indices = sorted(s.attrs["shard"]["index"] for s in shards)
    missing = sorted(set(range(count)) - set(indices))
    if missing or len(indices) != count:
        cmd = _store_command(shards[0].attrs, shards[0].path).split(" shard=")[0]
        raise IgnavError(
            f"{path} has shards {indices} of {count}; missing {missing}: run "
            + ", ".join(f"`{cmd} shard={i} num_shards={count}`" for i in missing)
        )


def shard_name(index: int, count: int) -> str:
    """File name of shard `index` of `count` inside a split folder."""
    return f"shard-{index:05d}-of-{count:05d}.zarr"


def store_paths(path: str | os.PathLike) -> list[Path]:
    """The single-store paths behind `path` (itself, or its shards), for per-store jobs."""
    path = Path(path)
    if _is_store(path):
        return [path]
    return [s.path for s in TrajectoryStore.open(path).shards]
