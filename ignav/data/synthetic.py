"""Synthetic trajectory stores (random frames and actions) for benchmarks and tests of the data path."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ignav.data.store import TrajectoryStoreWriter
from ignav.task import DIFFICULTIES, PATH_TYPES

_KINDS = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES]


def write_synthetic_store(
    path: Path,
    num_steps: Sequence[int],
    image_size: int,
    seed: int = 0,
    action_probs: Sequence[float] | None = None,
    attrs: dict | None = None,
) -> None:
    """A complete store with one episode per entry of `num_steps`; categories cycle through all six."""
    rng = np.random.default_rng(seed)
    num_steps = np.asarray(num_steps)
    E, N, S = len(num_steps), int(num_steps.sum()), image_size
    episodes = {
        "episode_id": np.array([f"e{i}" for i in range(E)]),
        "scene_id": np.array(["gridhouse/0"] * E),
        "path_type": np.array([_KINDS[i % len(_KINDS)][0] for i in range(E)]),
        "difficulty": np.array([_KINDS[i % len(_KINDS)][1] for i in range(E)]),
        "geodesic_distance": np.ones(E),
        "euclidean_distance": np.ones(E),
        "num_steps": num_steps,
        "expert_success": np.ones(E, bool),
        "expert_spl": np.ones(E),
        "expert_path_length": np.ones(E),
        "start_position": np.zeros((E, 2)),
        "start_heading": np.zeros(E),
    }
    action = rng.choice(4, N, p=action_probs)
    frames = {
        "rgb": rng.integers(0, 256, (N, S, S, 3), dtype=np.uint8),
        "action": action,
        "expert_action": action,
        "position": np.zeros((N, 2)),
        "heading": np.zeros(N),
        "collided": np.zeros(N, bool),
        "reward": np.zeros(N),
    }
    goals = {
        "rgb": rng.integers(0, 256, (E, S, S, 3), dtype=np.uint8),
        "position": np.zeros((E, 2)),
        "heading": np.zeros(E),
    }
    writer = TrajectoryStoreWriter(path, S, {"data_name": "synthetic", "split": path.stem, **(attrs or {})})
    writer.append(episodes, frames, goals)
    writer.finalize()
