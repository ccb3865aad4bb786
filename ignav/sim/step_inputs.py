"""Per-step extra policy inputs computed from the agent's pose, its goal and the last step (numpy).

Each name of `ignav.task.STEP_INPUTS` is a few float32 numbers per step that a policy configured
with `model.inputs=[...]` receives beside its observation (concatenated in the configured order):

- `goal_pose` (7, privileged, PointNav-style GPS + compass): the goal position in the agent's own
  frame, forward and left, divided by `GOAL_POSE_SCALE` metres; the Euclidean distance to it, divided
  by the same scale; cos and sin of its bearing (0 straight ahead, positive to the left, as
  `ignav.sim.visibility.bearing`); cos and sin of the goal heading relative to the agent's heading.
- `goal_pose_in_view` (8, privileged, but only what the camera shows): `goal_pose` while the goal
  is in view (`ignav.sim.visibility.in_view`: inside the field of view, no wall on the sight line,
  at any range), zeros while it is not, then the in-view bit. It is what an encoder that locates a
  visible goal perfectly could give the policy, so it bounds what issue 10's encoder targets buy.
- `goal_bearing_in_view` (3): of that, only cos and sin of the goal's bearing and the in-view bit:
  where in the view the goal is, without its distance or heading (what a detector gives).
- `goal_in_view` (1): the in-view bit alone: whether the goal is in view, not where (what a
  classifier of "is the goal in this view?" gives).
- `goal_overlap` (1): whether the goal image's content is in view: at least `OVERLAP_SEEN` of the
  goal view's horizon surfaces are (`ignav.sim.visibility.view_overlap`). Unlike the in-view bit,
  it is a question a camera can answer by matching what it sees to the goal image.
- `collided` (1, a bump sensor): 1.0 when the agent's previous action was a blocked move, else 0.0
  (0.0 before an episode's first action).
- `goal_estimate` (5, camera only): a goal localiser's answer from the goal image and the view
  (`ignav.localize.inputs.estimate_inputs`).
- `goal_tracked` (8, camera only): a goal tracker's goal, fed by that localiser's fixes and the
  agent's own moves, laid out as `goal_pose_in_view` (`ignav.localize.inputs.tracked_inputs`).
  Nothing here computes these two (`CAMERA_INPUTS`): training passes each frame's rows
  (`camera_rows`, ignav.localize.inputs.frame_camera_rows) and online the agent fills them.

The same functions serve training (vectorised over a store's frames: `frame_step_inputs`) and
rollouts (one env state: `env_step_inputs`), so both see identical numbers for identical poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.visibility import goal_overlap, overlap_seen
from ignav.sim.visibility import in_view as goal_in_view
from ignav.task import CAMERA_INPUTS, STEP_INPUT_DIMS, STEP_INPUTS

# The inputs that carry the goal's bearing, with the offsets of their (x, y) pairs that turn with it
# (`turn_goal_bearing`), and those that need the in-view bit of each step.
BEARING_PAIRS = {"goal_pose": (0, 3), "goal_pose_in_view": (0, 3), "goal_bearing_in_view": (0,)}
# Each in-view input's columns of `goal_pose_in_view` (the pose, cos and sin of the bearing at 3, 4,
# the bit at 7); their names are the in-view inputs.
IN_VIEW_COLUMNS = {
    "goal_pose_in_view": slice(None),
    "goal_bearing_in_view": [3, 4, 7],
    "goal_in_view": [7],
}
IN_VIEW_INPUTS = tuple(IN_VIEW_COLUMNS)
GOAL_INPUTS = ("goal_pose", *IN_VIEW_INPUTS)  # computed from the agent's pose and its goal
GOAL_POSE_SCALE = 5.0  # metres: the hard episodes' goals lie within 10 m, so values stay O(1)


def check_step_inputs(names, key: str = "model.inputs") -> list[str]:
    """The names as a list; IgnavError for an unknown or repeated name (one line naming the choices)."""
    if names is None:
        return []
    if isinstance(names, str):
        names = [names]
    names = [str(n) for n in names]
    unknown = [n for n in names if n not in STEP_INPUTS]
    if unknown:
        raise IgnavError(
            f"{key}: unknown input {unknown[0]!r}; choose from {', '.join(STEP_INPUTS)} "
            f"(e.g. {key}=[goal_pose])"
        )
    if len(set(names)) != len(names):
        raise IgnavError(f"{key}={names} names an input twice")
    return names


def step_input_dim(names: Sequence[str]) -> int:
    """Width E of the concatenated inputs of `names` (0 for none)."""
    return sum(STEP_INPUT_DIMS[n] for n in check_step_inputs(names))


def goal_pose(x, y, heading, goal_x, goal_y, goal_heading) -> np.ndarray:
    """float32 [..., 7]: the goal in the agent frame (see the module docstring); broadcasts."""
    x, y, heading = (np.asarray(v, np.float64) for v in (x, y, heading))
    goal_x, goal_y, goal_heading = (
        np.asarray(v, np.float64) for v in (goal_x, goal_y, goal_heading)
    )
    dx, dy = goal_x - x, goal_y - y
    c, s = np.cos(heading), np.sin(heading)
    forward, left = dx * c + dy * s, -dx * s + dy * c
    dist = np.hypot(dx, dy)
    bearing = np.arctan2(left, forward)  # 0 when the goal is at the agent's own position
    rel = goal_heading - heading
    out = np.stack(
        [
            forward / GOAL_POSE_SCALE,
            left / GOAL_POSE_SCALE,
            dist / GOAL_POSE_SCALE,
            np.cos(bearing),
            np.sin(bearing),
            np.cos(rel),
            np.sin(rel),
        ],
        axis=-1,
    )
    return out.astype(np.float32)


def goal_pose_in_view(pose: np.ndarray, visible) -> np.ndarray:
    """float32 [..., 8]: `goal_pose` rows [..., 7] where `visible` [...] is true, zeros elsewhere,
    then the visible bit."""
    visible = np.asarray(visible, bool)[..., None]
    return np.concatenate([np.where(visible, pose, 0.0), visible], axis=-1).astype(np.float32)


def goal_input(name: str, pose: np.ndarray, visible=None) -> np.ndarray:
    """The block of goal input `name` from `goal_pose` rows [..., 7] and in-view bits [...]."""
    if name == "goal_pose":
        return pose
    if visible is None:
        raise ValueError(f"{name} needs each step's in-view bit")
    return goal_pose_in_view(pose, visible)[..., IN_VIEW_COLUMNS[name]]


def overlap_bit(overlap) -> np.ndarray:
    """float32 [...]: 1.0 where a view overlap reaches `OVERLAP_SEEN` (the `goal_overlap` input)."""
    return overlap_seen(overlap).astype(np.float32)


def env_overlap(env) -> float:
    """`view_overlap` of a GridHouseEnv's current view with its episode's goal view."""
    s, ep = env.state, env.episode
    goal = (*ep.goal_position, ep.goal_heading)
    return goal_overlap(env.scene, s.x, s.y, s.heading, *goal, env.hfov_deg, env.camera_height)


def bearing_noise_radians(deg, names: Sequence[str], key: str, fix: str) -> float:
    """`deg` (a bearing error's std) in radians; IgnavError, one line naming `fix`, when it is above
    0 and `names` holds no input of `BEARING_PAIRS` for it to turn. `key` names the setting."""
    rad = math.radians(float(deg))
    names = check_step_inputs(names)
    if rad and not set(BEARING_PAIRS) & set(names):
        raise IgnavError(
            f"{key}={deg} turns a goal input's bearing ({', '.join(BEARING_PAIRS)}), but "
            f"model.inputs={names} has none; {fix}"
        )
    return rad


def turn_goal_bearing(values: np.ndarray, names: Sequence[str], angle) -> np.ndarray:
    """A copy of concatenated inputs [..., E] (`names` in order) with the goal's bearing in each
    block of `BEARING_PAIRS` moved by `angle` radians ([...] or a scalar; positive: to the left):
    the goal position (forward, left) and (cos, sin) of its bearing turn about the agent; distance
    and relative heading stay. Zeros (a goal out of view) stay zeros. An imperfect goal locator."""
    out = np.array(values, np.float32)
    c, s = np.cos(angle), np.sin(angle)
    at = 0
    for name in check_step_inputs(names):
        for i in BEARING_PAIRS.get(name, ()):
            i += at
            x, y = out[..., i].copy(), out[..., i + 1].copy()
            out[..., i], out[..., i + 1] = c * x - s * y, s * x + c * y
        at += STEP_INPUT_DIMS[name]
    return out


def previous_collided(collided: np.ndarray, episode_index: np.ndarray) -> np.ndarray:
    """bool [N]: frame f's previous step was blocked (collided[f-1] of the same episode)."""
    collided = np.asarray(collided, bool)
    episode_index = np.asarray(episode_index)
    out = np.zeros_like(collided)
    out[1:] = collided[:-1] & (episode_index[1:] == episode_index[:-1])
    return out


def frame_step_inputs(
    names: Sequence[str],
    position: np.ndarray,
    heading: np.ndarray,
    collided: np.ndarray,
    episode_index: np.ndarray,
    goal_position: np.ndarray,
    goal_heading: np.ndarray,
    in_view: np.ndarray | None = None,
    overlap: np.ndarray | None = None,
    camera_rows: dict | None = None,
) -> np.ndarray:
    """float32 [N, E] for a store's frames: pose [N,2] / [N] before acting, `collided` [N] of each
    frame's own step, `episode_index` [N] into the goals [E,2] / [E]; `in_view` [N] (whether each
    frame saw its goal, `ignav.data.goal_view`) is needed for `IN_VIEW_INPUTS` only, and `overlap`
    [N] (each frame's `view_overlap` with its goal view) for `goal_overlap` only, and
    `camera_rows` ({name: [N, width]}, each frame's rows) for `CAMERA_INPUTS` only."""
    names = check_step_inputs(names)
    n = len(heading)
    parts = []
    for name in names:
        if name in GOAL_INPUTS:
            g = np.asarray(episode_index, np.int64)
            gp, gh = np.asarray(goal_position)[g], np.asarray(goal_heading)[g]
            pose = goal_pose(position[:, 0], position[:, 1], heading, gp[:, 0], gp[:, 1], gh)
            parts.append(goal_input(name, pose, in_view))
        elif name == "goal_overlap":
            if overlap is None:
                raise ValueError("goal_overlap needs each frame's view overlap")
            parts.append(overlap_bit(overlap)[:, None])
        elif name == "collided":
            parts.append(previous_collided(collided, episode_index)[:, None].astype(np.float32))
        elif name in CAMERA_INPUTS:
            rows = (camera_rows or {}).get(name)
            if rows is None or np.shape(rows) != (n, STEP_INPUT_DIMS[name]):
                raise ValueError(
                    f"{name} needs each frame's camera rows [{n}, {STEP_INPUT_DIMS[name]}]"
                )
            parts.append(np.asarray(rows, np.float32))
    return np.concatenate(parts, axis=1) if parts else np.zeros((n, 0), np.float32)


def env_step_inputs(names: Sequence[str], env, seen: bool | None = None) -> np.ndarray:
    """float32 [E] for a GridHouseEnv's current state: its agent pose, episode goal, last collision.
    `seen` overrides the bit of `IN_VIEW_INPUTS` and of `goal_overlap` (None: computed from the
    env's scene)."""
    names = check_step_inputs(names)
    camera = [n for n in names if n in CAMERA_INPUTS]
    if camera:
        raise IgnavError(
            f"the env's step_inputs sensor cannot give {camera[0]}: a goal localiser computes it "
            "from the camera (the agent fills it; ignav.localize.inputs)"
        )
    parts = []
    for name in names:
        if name in GOAL_INPUTS:
            s, ep = env.state, env.episode
            gx, gy = ep.goal_position
            pose = goal_pose(s.x, s.y, s.heading, gx, gy, ep.goal_heading)
            bit = seen
            if name in IN_VIEW_INPUTS and bit is None:
                bit = goal_in_view(env.scene, s.x, s.y, s.heading, gx, gy, env.hfov_deg)
            parts.append(goal_input(name, pose, bit))
        elif name == "goal_overlap":
            bit = float(seen) if seen is not None else overlap_bit(env_overlap(env))
            parts.append(np.array([bit], np.float32))
        elif name == "collided":
            parts.append(np.array([float(bool(env.collided))], np.float32))
    return np.concatenate(parts) if parts else np.zeros(0, np.float32)
