"""The feature cache inside a trajectory store: `features/<key>/` of one frozen encoder.

Layout: `frames [N,D] f16`, `goals [E,D] f16`; attrs encoder, key, dim, fingerprint (of the
encoder's settings), frames_done, goals_done, complete. `FeatureWriter` writes (or resumes) one
group chunk by chunk with a progress attribute after each block and the complete marker last; a
group written by a different encoder under the same key is refused. The readers below take an
open TrajectoryStore (one store or a folder of shards) and say how to build what is missing.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import zarr

from ignav.data.store import TrajectoryStore, _Shard
from ignav.errors import IgnavError

FEATURES_CHUNK = 512


def feature_keys(store: TrajectoryStore) -> list[str]:
    """Feature keys whose cache is complete in every shard."""
    keys = None
    for shard in store.shards:
        have = set()
        if "features" in shard.root:
            for key, group in shard.root["features"].groups():
                if group.attrs.get("complete") is True:
                    have.add(key)
        keys = have if keys is None else keys & have
    return sorted(keys or ())


def features_command(store: TrajectoryStore, key: str) -> str:
    """The command that builds features `key` for this store."""
    attrs = store.attrs
    name = key.split(".")[0]
    data = attrs.get("data_name", store.path.parent.name)
    split = attrs.get("split", "<split>")
    return f"python -m ignav.features data={data} split={split} encoder={name}"


def load_features(store: TrajectoryStore, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Cached (frames [N,D], goals [E,D]) float16 features; IgnavError with the fix if absent."""
    cmd = features_command(store, key)
    hint = f"build them with `{cmd}` (plus the same encoder.* overrides as this run)"
    frames, goals = [], []
    for shard in store.shards:
        path = f"features/{key}"
        if path not in shard.root:
            have = feature_keys(store)
            raise IgnavError(
                f"features {key!r} are not cached in {shard.path} (cached: {have or 'none'}); "
                f"{hint}"
            )
        group = shard.root[path]
        attrs = dict(group.attrs)
        if attrs.get("complete") is not True:
            raise IgnavError(
                f"features {key!r} in {shard.path} are partial "
                f"({attrs.get('frames_done', 0)}/{shard.num_frames} frames); "
                f"rerun `{cmd}` to finish them"
            )
        dim = int(attrs["dim"])
        try:
            f = shard.read_any(f"{path}/frames", (shard.num_frames, dim))
            g = shard.read_any(f"{path}/goals", (shard.num_episodes, dim))
        except IgnavError as err:
            raise IgnavError(f"{err} ({hint} after deleting {shard.path / path})") from None
        frames.append(f)
        goals.append(g)
    dims = {f.shape[1] for f in frames}
    if len(dims) > 1:
        raise IgnavError(f"features {key!r} differ in width across shards {dims}; {hint}")
    return np.concatenate(frames), np.concatenate(goals)


def feature_attrs(store: TrajectoryStore, key: str) -> dict:
    """Attributes of a cached feature group (encoder name, recipe, dim, fingerprint)."""
    return dict(store.shards[0].root[f"features/{key}"].attrs)


class FeatureWriter:
    """Write (or resume) one `features/<key>` group of a single store, chunk by chunk."""

    def __init__(self, store_path: str | os.PathLike, key: str, dim: int, attrs: dict):
        self.path = Path(store_path)
        # Attributes only: the job that writes features has just opened (and fully checked) it.
        shard = _Shard(self.path, None, check_arrays=False)
        self.num_frames, self.num_goals = shard.num_frames, shard.num_episodes
        root = zarr.open_group(str(self.path), mode="r+")
        self.created_parent = "features" not in root
        features = root.require_group("features")
        fingerprint = json.dumps(attrs, sort_keys=True)
        self.key, self.created = key, key not in features  # created: discard() may take it back
        if key in features:
            group = features[key]
            old = group.attrs.get("fingerprint")
            if old != fingerprint or int(group.attrs.get("dim", -1)) != dim:
                raise IgnavError(
                    f"{self.path}/features/{key} was written by a different encoder "
                    f"({old}) than the configured one ({fingerprint}); refusing to mix them. "
                    f"Delete {self.path / 'features' / key} to rebuild it"
                )
        else:
            group = features.create_group(key)
            for name, rows in (("frames", self.num_frames), ("goals", self.num_goals)):
                group.create_array(
                    name,
                    shape=(rows, dim),
                    dtype=np.float16,
                    chunks=(FEATURES_CHUNK, dim),
                    config={"write_empty_chunks": True},
                )
            group.attrs.update(
                {
                    **attrs,
                    "key": key,
                    "dim": dim,
                    "fingerprint": fingerprint,
                    "frames_done": 0,
                    "goals_done": 0,
                    "complete": False,
                }
            )
        self.group = group
        self.arrays = {name: group[name] for name in ("frames", "goals")}

    def discard(self) -> None:
        """Remove the group this writer created (and `features/` if it created that too)."""
        if self.created:
            shutil.rmtree(self.path / "features" / self.key, ignore_errors=True)
        if self.created_parent:
            shutil.rmtree(self.path / "features", ignore_errors=True)

    @property
    def complete(self) -> bool:
        """Whether this group is already finished."""
        return self.group.attrs.get("complete") is True

    def done(self, name: str) -> int:
        """Rows of `frames` or `goals` already written."""
        return int(self.group.attrs[f"{name}_done"])

    def write(self, name: str, start: int, values: np.ndarray) -> None:
        """Write rows [start, start+len) and advance the progress marker (only forward, in order)."""
        if start != self.done(name):
            raise ValueError(f"{name}: writing at {start} but {self.done(name)} rows are done")
        self.arrays[name][start : start + len(values)] = values.astype(np.float16)
        # Progress is recorded after the data, so a crash re-does at most this block.
        self.group.attrs[f"{name}_done"] = start + len(values)

    def finalize(self) -> None:
        """Set the complete marker once every frame and goal row is written."""
        if self.done("frames") != self.num_frames or self.done("goals") != self.num_goals:
            raise ValueError("finalize before all rows were written")
        self.group.attrs["complete"] = True
