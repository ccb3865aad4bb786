"""Per-frame geodesic distance to the episode's goal: the targets of the policy's goal-distance head.

Stores do not hold it, but they hold everything it follows from: each frame's position (the pose
before acting), each episode's goal position and scene id, and the simulator settings the scenes were
built with (GridHouse scenes are procedural from their seeds). `goal_distances(store)` rebuilds each
scene, takes the geodesic field to each goal (ignav.sim.nav, the same field the env's
`distance_to_goal` and the expert read) and queries it at the episode's frames, so stores collected
before the head existed work as they are.

That costs a distance field per episode (tenths of a second each), so the result is cached in
`cache_dir` under a key hashed from what determines it: the frame positions, the goal positions, the
scene ids and the simulator settings. A changed store therefore never reads a stale cache, and the
store itself is never written (it may be read-only or shared).
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import numpy as np

from ignav.io import atomic_file

log = logging.getLogger(__name__)


def _inputs(store) -> tuple[np.ndarray, np.ndarray, list[str], dict]:
    pos = np.asarray(store.read_frames("position", 0, store.num_frames), np.float32)
    goals = np.asarray(store.read_goals("position", slice(None)), np.float32)
    scene_ids = [str(s) for s in store.episodes["scene_id"]]
    return pos, goals, scene_ids, dict(store.attrs.get("sim", {}) or {})


def cache_key(pos, goals, scene_ids, sim, episodes) -> str:
    """The cache key of a store's distances: a hash of everything they are computed from."""
    h = hashlib.blake2b(digest_size=10)
    h.update(np.ascontiguousarray(pos).tobytes())
    h.update(np.ascontiguousarray(goals).tobytes())
    h.update(np.asarray(episodes["frame_start"], np.int64).tobytes())
    h.update(np.asarray(episodes["num_steps"], np.int64).tobytes())
    h.update(json.dumps([scene_ids, sim], sort_keys=True, default=str).encode())
    return h.hexdigest()


def compute_goal_distances(pos, goals, scene_ids, sim, episodes) -> np.ndarray:
    """float32 [num frames]: geodesic distance (m) from each frame's position to its episode's goal."""
    from ignav.sim.env import load_scene
    from ignav.sim.scenes import scene_config

    scene_cfg = scene_config(sim)
    out = np.full(len(pos), np.nan, np.float32)
    starts = np.asarray(episodes["frame_start"], np.int64)
    steps = np.asarray(episodes["num_steps"], np.int64)
    for e in range(len(starts)):
        _, nav = load_scene(scene_ids[e], scene_cfg)
        s, n = int(starts[e]), int(steps[e])
        field = nav.distance_field((float(goals[e][0]), float(goals[e][1])))
        out[s : s + n] = field.distances(pos[s : s + n])
    return out


def goal_distances(store, cache_dir: str | Path | None = None) -> np.ndarray:
    """float32 [num frames]: each frame's geodesic distance to its goal, cached in `cache_dir`."""
    pos, goals, scene_ids, sim = _inputs(store)
    episodes = store.episodes
    path = None
    if cache_dir is not None:
        key = cache_key(pos, goals, scene_ids, sim, episodes)
        path = Path(cache_dir) / f"goal_distance-{key}.npy"
        if path.is_file():
            cached = np.load(path)
            if cached.shape == (len(pos),):
                return cached
    log.info("computing goal distances for %d frames of %s", len(pos), store.path)
    out = compute_goal_distances(pos, goals, scene_ids, sim, episodes)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path) as tmp:
            with open(tmp, "wb") as f:
                np.save(f, out)
    return out
