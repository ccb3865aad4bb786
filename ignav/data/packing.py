"""A scene's expert episodes as flat arrays: the collection's work file and the store writer's input.

One work file (`scene-<seed>.npz`) per collected scene holds four groups of arrays, named
`<group>/<name>`: `ep/` the store's episode columns, `frame/` its frame fields, `goal/` its goal
fields, `def/` the exact (float64) episode definitions for the Habitat json, plus the expert's
`attempts` and `successes` per category. `pack_scene` builds them, `unpack_scene` reads them back
into the writer's three column groups and the Episode list.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

from ignav.io import atomic_file
from ignav.sim.episodes import Episode

_FRAME_DTYPES = {
    "rgb": np.uint8,
    "action": np.int8,
    "expert_action": np.int8,
    "position": np.float32,
    "heading": np.float32,
    "collided": bool,
    "reward": np.float32,
}


class ExpertEpisode(NamedTuple):
    """One expert rollout: the episode, its per-frame lists, the final info and the goal view."""

    episode: Episode
    frames: dict[str, list]
    info: dict
    goal_rgb: np.ndarray


class ScenePart(NamedTuple):
    """A work file read back: the store writer's column groups, the episodes, expert counts."""

    episodes: dict[str, np.ndarray]
    frames: dict[str, np.ndarray]
    goals: dict[str, np.ndarray]
    definitions: list[Episode]
    attempts: np.ndarray
    successes: np.ndarray


def pack_scene(
    scene_seed: int, kept: list[ExpertEpisode], attempts, successes, categories, size: int
) -> dict[str, np.ndarray]:
    """Flatten a scene's episodes into `<group>/<name>` arrays (the work file's content)."""
    out: dict[str, np.ndarray] = {}
    e = len(kept)
    eps = [k.episode for k in kept]
    out["ep/episode_id"] = np.array([f"{scene_seed}-{i:05d}" for i in range(e)], dtype=np.str_)
    out["ep/scene_id"] = np.array([ep.scene_id for ep in eps], dtype=np.str_)
    out["ep/path_type"] = np.array([ep.path_type for ep in eps], dtype=np.str_)
    out["ep/difficulty"] = np.array([ep.difficulty for ep in eps], dtype=np.str_)
    out["ep/geodesic_distance"] = np.array([ep.geodesic_distance for ep in eps], np.float32)
    out["ep/euclidean_distance"] = np.array([ep.euclidean_distance for ep in eps], np.float32)
    out["ep/num_steps"] = np.array([len(k.frames["action"]) for k in kept], np.int32)
    out["ep/expert_success"] = np.array([bool(k.info["success"]) for k in kept], bool)
    out["ep/expert_spl"] = np.array([k.info["spl"] for k in kept], np.float32)
    out["ep/expert_path_length"] = np.array([k.info["path_length"] for k in kept], np.float32)
    out["ep/start_position"] = np.array([ep.start_position for ep in eps], np.float32).reshape(e, 2)
    out["ep/start_heading"] = np.array([ep.start_heading for ep in eps], np.float32)
    out["goal/rgb"] = np.array([k.goal_rgb for k in kept], np.uint8).reshape(e, size, size, 3)
    out["goal/position"] = np.array([ep.goal_position for ep in eps], np.float32).reshape(e, 2)
    out["goal/heading"] = np.array([ep.goal_heading for ep in eps], np.float32)
    # Exact episode definitions for the Habitat json (float64, as sampled).
    out["def/start_position"] = np.array([ep.start_position for ep in eps], np.float64).reshape(
        e, 2
    )
    out["def/goal_position"] = np.array([ep.goal_position for ep in eps], np.float64).reshape(e, 2)
    out["def/headings"] = np.array([(ep.start_heading, ep.goal_heading) for ep in eps]).reshape(
        e, 2
    )
    out["def/distances"] = np.array(
        [(ep.geodesic_distance, ep.euclidean_distance) for ep in eps]
    ).reshape(e, 2)
    for name, dtype in _FRAME_DTYPES.items():
        arr = np.array([v for k in kept for v in k.frames[name]], dtype=dtype)
        if name == "rgb":
            arr = arr.reshape(-1, size, size, 3)
        elif name == "position":
            arr = arr.reshape(-1, 2)
        out[f"frame/{name}"] = arr
    out["attempts"] = np.array([attempts[c] for c in categories], np.int64)
    out["successes"] = np.array([successes[c] for c in categories], np.int64)
    return out


def write_scene_file(path: str | os.PathLike, packed: dict[str, np.ndarray]) -> None:
    """Write a packed scene as its work file, atomically."""
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **packed)


def _group(part: dict[str, np.ndarray], group: str) -> dict[str, np.ndarray]:
    prefix = f"{group}/"
    return {k.removeprefix(prefix): v for k, v in part.items() if k.startswith(prefix)}


def unpack_scene(path: str | os.PathLike) -> ScenePart:
    """Read a work file back into the store writer's column groups and the episode definitions."""
    with np.load(path) as z:
        part = {k: z[k] for k in z.files}
    ep, d = _group(part, "ep"), _group(part, "def")
    definitions = []
    for i, eid in enumerate(ep["episode_id"]):
        sp, gp = d["start_position"][i], d["goal_position"][i]
        sh, gh = d["headings"][i]
        geo, euc = d["distances"][i]
        definitions.append(
            Episode(
                str(eid),
                str(ep["scene_id"][i]),
                (float(sp[0]), float(sp[1])),
                float(sh),
                (float(gp[0]), float(gp[1])),
                float(gh),
                float(geo),
                float(euc),
                str(ep["path_type"][i]),
                str(ep["difficulty"][i]),
            )
        )
    return ScenePart(
        ep,
        _group(part, "frame"),
        _group(part, "goal"),
        definitions,
        part["attempts"],
        part["successes"],
    )
