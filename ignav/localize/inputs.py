"""A localiser's or a tracker's goal as a policy's per-step inputs (numpy), never the simulator's.

- `estimate_inputs(estimate)`: the `goal_estimate` input (`model.inputs=[goal_estimate]`), float32
  [B, 5]: the in-view score, cos and sin of the bearing, the log of the range in metres (0 without
  a fix) and the confidence (0: no fix).
- `goal_tracked`: a tracker's goal (`GoalTracker.goal()`) laid out as `goal_pose_in_view`
  (`tracked_inputs(["goal_pose_in_view"], goal)`), camera only in training and online alike.
- `frame_camera_rows(names, estimates, store_path)`: those rows for every frame of a store, from
  the localiser's answers for its frames (`ignav.localize.cache`); `goal_tracked` runs the tracker
  (default `TrackerConfig`) along each episode through the actions taken, a blocked step not
  moving it, as the agent's tracker does online.
- `tracked_inputs(names, goal)`: the simulator's goal inputs (`goal_pose` and its in-view variants,
  `ignav.sim.step_inputs.GOAL_INPUTS`) rebuilt from a tracker's goal (`GoalTracker.goal()`), for a
  policy trained with the privileged pose and run on the camera (`eval.goal_source=tracker`). The
  pose is the tracked goal's position and heading in the agent's frame, as `goal_pose` computes it;
  the in-view bit is "tracked and inside the field of view" (the tracker cannot see occlusion).
  Without a track every block is zeros, as the in-view inputs are for a goal out of view.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ignav.localize.base import GoalEstimate
from ignav.localize.tracker import replay
from ignav.sim.step_inputs import (
    CAMERA_INPUTS,
    GOAL_INPUTS,
    check_step_inputs,
    goal_input,
    goal_pose,
)


def estimate_inputs(estimate: GoalEstimate) -> np.ndarray:
    """float32 [B, 5]: the `goal_estimate` rows of an estimate (see the module docstring)."""
    fix = np.asarray(estimate.confidence, np.float64) > 0
    rng = np.asarray(estimate.range, np.float64)
    log_range = np.where(fix & np.isfinite(rng), np.log(np.maximum(np.nan_to_num(rng), 1e-3)), 0.0)
    bearing = np.where(fix, np.asarray(estimate.bearing, np.float64), 0.0)
    out = np.stack(
        [
            np.asarray(estimate.in_view, np.float64),
            np.cos(bearing),
            np.sin(bearing),
            log_range,
            np.where(fix, estimate.confidence, 0.0),
        ],
        axis=1,
    )
    return out.astype(np.float32)


def tracked_inputs(names: Sequence[str], goal: GoalEstimate) -> np.ndarray:
    """float32 [B, E]: the blocks of `names` (each one of GOAL_INPUTS) from a tracker's goal."""
    names = check_step_inputs(names)
    other = [n for n in names if n not in GOAL_INPUTS]
    if other:
        raise ValueError(f"a tracker gives only the goal inputs {GOAL_INPUTS}, not {other}")
    tracked = np.asarray(goal.confidence, np.float64) > 0
    rng = np.where(tracked, np.nan_to_num(np.asarray(goal.range, np.float64)), 0.0)
    bearing = np.asarray(goal.bearing, np.float64)
    zero = np.zeros(len(rng))
    pose = goal_pose(zero, zero, zero, rng * np.cos(bearing), rng * np.sin(bearing), goal.heading)
    pose = np.where(tracked[:, None], pose, 0.0).astype(np.float32)
    visible = tracked & (np.asarray(goal.in_view, np.float64) > 0.5)
    parts = [goal_input(n, pose, visible) for n in names]
    return np.concatenate(parts, axis=1).astype(np.float32)


def camera_rows(name: str, estimate: GoalEstimate, tracked: GoalEstimate | None) -> np.ndarray:
    """float32 [B, width]: camera input `name` from a localiser's estimate and a tracker's goal."""
    if name == "goal_estimate":
        return estimate_inputs(estimate)
    if name == "goal_tracked":
        return tracked_inputs(["goal_pose_in_view"], tracked)
    raise ValueError(f"{name!r} is not a camera input ({', '.join(CAMERA_INPUTS)})")


def frame_camera_rows(names, estimates: GoalEstimate, store_path) -> dict[str, np.ndarray]:
    """{input: float32 [N, width]} for the camera inputs among `names`, every frame of a store."""
    from ignav.data.store import TrajectoryStore

    names = [n for n in check_step_inputs(names) if n in CAMERA_INPUTS]
    tracked = None
    if "goal_tracked" in names:
        store = TrajectoryStore.open(store_path)
        n = store.num_frames
        tracked = replay(
            estimates,
            store.read_frames("episode_index", 0, n),
            store.read_frames("action", 0, n),
            store.read_frames("collided", 0, n),
        )
    return {name: camera_rows(name, estimates, tracked) for name in names}
