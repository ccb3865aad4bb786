"""Windows of T steps cut from trajectories, and the sampler/dataset that serve them as batches.

A window is a key (episode, start). Training draws one window per trajectory per epoch with a uniform
random start (the paper's scheme), seeded by (seed, epoch) so every epoch differs but a run - and a run
resumed from a checkpoint - sees the same windows. `windows_per_trajectory` draws more: n per trajectory,
or "proportional" (ceil(num_steps / T), as many as the trajectory's non-overlapping windows), each start
uniform and independent, all windows of the epoch shuffled together; 1 is the paper's scheme, bitwise. Validation/test use every non-overlapping window
(starts 0, T, 2T, ...), so each step of each trajectory is scored exactly once; the last window of a
trajectory and trajectories shorter than T are padded at the end and masked. Padding only ever comes
last, which is what lets the causal policy ignore it without an attention mask.

All randomness lives in `WindowSampler` (not in the dataset or DataLoader workers), and the sampler
shards windows across DDP processes itself, so the trainer runs with `use_distributed_sampler=False`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import torch
from torch.utils.data import Dataset, Sampler

from ignav.task import BOS


def random_starts(num_steps: np.ndarray, T: int, rng: np.random.Generator) -> np.ndarray:
    """One uniform start per trajectory in [0, max(n - T, 0)] (a whole window wherever it fits)."""
    return rng.integers(0, np.maximum(num_steps - T, 0) + 1)


PROPORTIONAL = "proportional"


def window_counts(num_steps: np.ndarray, T: int, per_trajectory: int | str = 1) -> np.ndarray:
    """Random windows per trajectory and epoch [E]: `per_trajectory` each, or, for "proportional",
    ceil(n / T) (at least 1; a trajectory's number of non-overlapping windows)."""
    num_steps = np.asarray(num_steps, dtype=np.int64)
    if per_trajectory == PROPORTIONAL:
        return np.maximum((num_steps + T - 1) // T, 1)
    return np.full(len(num_steps), int(per_trajectory), dtype=np.int64)


def check_windows_per_trajectory(value) -> int | str:
    """`value` if it is an integer >= 1 or "proportional", else ValueError naming the choices."""
    if value == PROPORTIONAL:
        return PROPORTIONAL
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(
            f"windows_per_trajectory={value!r}: give an integer >= 1 (random windows per "
            f"trajectory per epoch) or {PROPORTIONAL!r} (ceil(num_steps / T) per trajectory)"
        )
    return int(value)


def sequential_windows(num_steps: np.ndarray, T: int) -> np.ndarray:
    """All non-overlapping windows as rows (trajectory, start): starts 0, T, 2T, ... < n."""
    counts = np.maximum((num_steps + T - 1) // T, 1)
    traj = np.repeat(np.arange(len(num_steps)), counts)
    first = np.cumsum(counts) - counts
    start = (np.arange(counts.sum()) - np.repeat(first, counts)) * T
    return np.stack([traj, start], axis=1).astype(np.int64)


def _distributed() -> tuple[int, int]:
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_rank(), torch.distributed.get_world_size()
    return 0, 1


class WindowSampler(Sampler):
    """Yields window keys (trajectory, start): random per epoch (train) or all sequential (eval).

    Args:
        num_steps: steps per trajectory [E].
        T: window length.
        mode: "random" (random-start windows, shuffled) or "sequential".
        seed: base seed; epoch e uses (seed, e).
        windows_per_trajectory: mode "random" only: windows per trajectory per epoch, an integer
            >= 1 (1: the paper's one window) or "proportional" (ceil(num_steps / T)).
    """

    def __init__(
        self,
        num_steps: np.ndarray,
        T: int,
        mode: str = "random",
        seed: int = 0,
        windows_per_trajectory: int | str = 1,
    ):
        if mode not in ("random", "sequential"):
            raise ValueError(f"mode must be 'random' or 'sequential', got {mode!r}")
        self.num_steps = np.asarray(num_steps, dtype=np.int64)
        self.T, self.mode, self.seed, self.epoch = T, mode, seed, 0
        self.per_trajectory = check_windows_per_trajectory(windows_per_trajectory)

    def set_epoch(self, epoch: int) -> None:
        """Called by Lightning at the start of each training epoch."""
        self.epoch = epoch

    def keys(self) -> np.ndarray:
        """This epoch's keys [K, 2] for this process (before batching)."""
        if self.mode == "sequential":
            keys = sequential_windows(self.num_steps, self.T)
        else:
            rng = np.random.default_rng((self.seed, self.epoch))
            # With one window each this is exactly the paper's draw (same generator calls).
            counts = window_counts(self.num_steps, self.T, self.per_trajectory)
            traj = np.repeat(np.arange(len(self.num_steps)), counts)
            starts = random_starts(self.num_steps[traj], self.T, rng)
            order = rng.permutation(len(traj))
            keys = np.stack([traj[order], starts[order]], axis=1)
        rank, world = _distributed()
        if world > 1 and self.mode == "random":
            # Every process must run the same number of training steps (else DDP's gradient
            # all-reduce hangs): wrap around to a multiple of the world size.
            keys = np.concatenate([keys, keys[: (-len(keys)) % world]])
        # Eval shards stay unpadded: a duplicated window would be counted twice by the metrics.
        return keys[rank::world]

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return iter(map(tuple, self.keys().tolist()))

    def __len__(self) -> int:
        return len(self.keys())


class WindowDataset(Dataset):
    """Turns window keys into batches of goal/obs features, previous/target actions and masks.

    `frames` [N,D] and `goals` [E,D] hold cached features (any dtype; batches are float32) and
    `actions` [N] the action taken at each frame (the previous-action inputs) and `labels` [N] the
    expert's action in that state (the targets; the same unless collect injected noise). `episodes` has per-trajectory arrays
    frame_start, num_steps, path_type, difficulty (codes) of the selected trajectories; `goal_index`
    maps each selected trajectory to its row in `goals`. With `images` (a callable (frame_index [B,T],
    goal_index [B]) -> (obs_rgb [B,T,H,W,3], goal_rgb [B,H,W,3]) uint8) batches carry images to be
    encoded on the fly instead of features. With `step_inputs` [N, E] (per-frame extra policy
    inputs, ignav.sim.step_inputs) batches also carry `step_inputs` [B, T, E], zeros where padded.
    With `distances` [N] (each frame's geodesic distance to its goal, ignav.data.distances) batches
    also carry `goal_distance` [B,T] float32 (0 where padded).
    """

    def __init__(
        self,
        frames: torch.Tensor | None,
        goals: torch.Tensor | None,
        actions: torch.Tensor,
        labels: torch.Tensor | None,
        episodes: dict[str, np.ndarray],
        goal_index: np.ndarray,
        T: int,
        images: Callable | None = None,
        step_inputs: torch.Tensor | None = None,
        distances: torch.Tensor | None = None,
    ):
        self.frames, self.goals, self.actions = frames, goals, actions.long()
        self.distances = None if distances is None else torch.as_tensor(distances).float()
        self.labels = self.actions if labels is None else labels.long()
        self.frame_start = torch.as_tensor(episodes["frame_start"], dtype=torch.long)
        self.num_steps = torch.as_tensor(episodes["num_steps"], dtype=torch.long)
        self.path_type = torch.as_tensor(episodes["path_type"], dtype=torch.long)
        self.difficulty = torch.as_tensor(episodes["difficulty"], dtype=torch.long)
        self.goal_index = torch.as_tensor(goal_index, dtype=torch.long)
        self.T, self.images = T, images
        self.step_inputs = step_inputs

    def __len__(self) -> int:
        return len(self.num_steps)

    def __getitem__(self, key: tuple[int, int]) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([key]).items()}

    def __getitems__(self, keys: list[tuple[int, int]]) -> dict[str, torch.Tensor]:
        """Gather a whole batch at once (vectorised; the DataLoader's collate_fn passes it through)."""
        keys_t = torch.as_tensor(keys, dtype=torch.long).view(-1, 2)
        traj, start = keys_t[:, 0], keys_t[:, 1]  # [B], [B]
        n = self.num_steps[traj]  # [B]
        step = start[:, None] + torch.arange(self.T)  # [B, T] step within the trajectory
        mask = step < n[:, None]  # [B, T]
        step = torch.minimum(step, n[:, None] - 1)  # padded steps repeat the last frame
        frame = self.frame_start[traj][:, None] + step  # [B, T] global frame index
        target = torch.where(mask, self.labels[frame], 0)
        prev = torch.where(step > 0, self.actions[(frame - 1).clamp_min(0)], BOS)
        batch = {
            "prev_actions": torch.where(mask, prev, BOS),
            "target": target,
            "mask": mask,
            "trajectory": traj,
            "start": start,
            "window_index": start // self.T,
            "path_type": self.path_type[traj],
            "difficulty": self.difficulty[traj],
        }
        if self.step_inputs is not None:
            m = mask[..., None].to(self.step_inputs.dtype)
            batch["step_inputs"] = (self.step_inputs[frame] * m).float()  # [B, T, E]
        if self.distances is not None:
            batch["goal_distance"] = torch.where(mask, self.distances[frame], 0.0)
        goal = self.goal_index[traj]
        if self.images is not None:
            batch["obs_rgb"], batch["goal_rgb"] = self.images(frame, goal)
        else:
            m = mask[..., None].to(self.frames.dtype)
            batch["obs"] = (self.frames[frame] * m).float()  # [B, T, D], zeros where padded
            batch["goal"] = self.goals[goal].float()  # [B, D]
        return batch


def passthrough(batch):
    """collate_fn for WindowDataset, whose __getitems__ already returns a batch."""
    return batch
