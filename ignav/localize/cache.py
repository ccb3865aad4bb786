"""A goal localiser's answers for every frame of a store, cached beside its features.

A policy trained with a camera input (`model.inputs=[goal_estimate]` or `[goal_tracked]`) reads, at
every frame, what its goal localiser says of (the episode's goal image, the frame's view), as it
will online. The localiser is named by
`model.localizer` and rebuilt from its full settings (`localizer_settings`), so the cache key
(`settings_key`: the name and a hash of every setting, the camera included, but for those a
config names `SPEED_ONLY`) changes with any of them. Layout, under the store's dataset folder:

    goal_estimates/<key>/<split>.npy     float64 [N, 5]: the `GoalEstimate` fields (`FIELDS`)
    goal_estimates/<key>/<split>.json    the settings, the store's fingerprint and frame count
    goal_estimates/<key>/<split>.parts/  blocks of a run in progress (a rerun resumes from them)

A cache of another store (fingerprint or frame count) is recomputed; files are written atomically.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ignav.data.store import TrajectoryStore
from ignav.io import atomic_file
from ignav.localize.base import GoalEstimate, Localizer

BLOCK = 512  # frames per saved block: a rerun after an interruption loses at most one
FIELDS = ("in_view", "bearing", "range", "confidence", "heading")  # the columns of a cache
FORMAT = 2  # bumped when the columns change: an older cache is recomputed


def as_array(estimate: GoalEstimate) -> np.ndarray:
    """float64 [B, 5]: an estimate's `FIELDS` as columns."""
    return np.stack([np.asarray(getattr(estimate, f), np.float64) for f in FIELDS], axis=1)


def as_estimate(values: np.ndarray) -> GoalEstimate:
    """The estimate of `as_array`'s columns."""
    return GoalEstimate(**{f: np.asarray(values[:, i]) for i, f in enumerate(FIELDS)})


def localizer_settings(localizer: Localizer) -> dict:
    """Every setting of a built localiser that can change its answers, as plain JSON-able values
    (name, camera, config; a config's `SPEED_ONLY` fields, such as how many images go through a
    network at once, are left out: the same answers share one cache and one checkpoint key)."""
    config = getattr(localizer, "config", None)
    fields = asdict(config) if config is not None else {}
    for name in getattr(config, "SPEED_ONLY", ()):
        fields.pop(name, None)
    return {"name": localizer.name, "camera": asdict(localizer.camera), "config": fields}


def settings_key(settings: dict) -> str:
    """`<name>-<hash>`: the cache key of a localiser's settings."""
    blob = json.dumps(settings, sort_keys=True, default=str).encode()
    return f"{settings['name']}-{hashlib.sha1(blob).hexdigest()[:10]}"


def frame_estimates(store_path, localizer: Localizer, progress: bool = True) -> GoalEstimate:
    """`localizer`'s estimate of (goal image, view) for every frame of the store at `store_path`,
    from the cache when it holds it, else computed (resumably)."""
    store_path = Path(store_path)
    store = TrajectoryStore.open(store_path)
    n = store.num_frames
    settings = localizer_settings(localizer)
    folder = store_path.parent / "goal_estimates" / settings_key(settings)
    split = store_path.name.removesuffix(".zarr")
    final, meta = folder / f"{split}.npy", folder / f"{split}.json"
    manifest = {
        "format": FORMAT,
        "settings": settings,
        "store": str(store_path.name),
        "store_fingerprint": store.attrs.get("fingerprint"),
        "num_frames": int(n),
    }
    manifest = json.loads(json.dumps(manifest, sort_keys=True, default=str))  # as it reads back
    if final.exists() and meta.exists() and json.loads(meta.read_text()) == manifest:
        values = np.load(final)
        if values.shape == (n, len(FIELDS)):
            return as_estimate(values)
    parts = folder / f"{split}.parts"
    stamp = parts / "manifest.json"
    if parts.exists() and (not stamp.exists() or json.loads(stamp.read_text()) != manifest):
        shutil.rmtree(parts)  # blocks of another store or other settings
    parts.mkdir(parents=True, exist_ok=True)
    stamp.write_text(json.dumps(manifest, sort_keys=True))
    episode = store.read_frames("episode_index", 0, n)
    blocks = []
    bar = tqdm(
        total=n, desc=f"goal estimates {store_path.name}", unit="frame", disable=not progress
    )
    for start in range(0, n, BLOCK):
        stop = min(start + BLOCK, n)
        path = parts / f"{start:09d}.npy"
        if path.exists():
            blocks.append(np.load(path))
        else:
            views = store.read_frames("rgb", start, stop)
            idx = episode[start:stop]
            goals = store.read_goals("rgb", np.unique(idx))
            goal_of = {int(e): i for i, e in enumerate(np.unique(idx))}
            goal_rgb = goals[[goal_of[int(e)] for e in idx]]
            rows = as_array(localizer.estimate(goal_rgb, views))
            with atomic_file(path) as tmp, open(tmp, "wb") as f:
                np.save(f, rows)
            blocks.append(rows)
        bar.update(stop - start)
    bar.close()
    values = np.concatenate(blocks) if blocks else np.zeros((0, len(FIELDS)))
    with atomic_file(final) as tmp, open(tmp, "wb") as f:
        np.save(f, values)
    with atomic_file(meta) as tmp:
        Path(tmp).write_text(json.dumps(manifest, sort_keys=True))
    shutil.rmtree(parts, ignore_errors=True)
    return as_estimate(values)
