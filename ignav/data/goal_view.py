"""Whether each stored frame saw its episode's goal (`ignav.sim.visibility.in_view` at its pose), and
how much of its goal view it saw (`view_overlap`, for the `goal_overlap` input).

Stores do not hold it, but its inputs: each frame's pose (before acting), each episode's goal
position and scene id, and the simulator settings the scenes were built with. Used to split results
by "goal in view" (`ignav.analysis.predictability`, `ignav.analysis.turn_split`) and by the DataModule for the
in-view step inputs (`goal_pose_in_view`, `goal_bearing_in_view`).
"""

from __future__ import annotations

import math

import numpy as np

from ignav.sim.env import load_scene
from ignav.sim.scenes import scene_config
from ignav.sim.visibility import goal_overlap, in_view


def _per_frame(store, hfov_deg, value, dtype) -> np.ndarray:
    """[num_frames] of value(scene, frame pose (x, y, heading), goal (x, y, heading), hfov)."""
    sim = store.attrs.get("sim", {}) or {}
    hfov = float(hfov_deg if hfov_deg is not None else sim.get("hfov_deg", 90.0))
    scene_cfg = scene_config(sim)
    ep = store.episodes
    goals = store.read_goals("position", slice(None))
    goal_headings = store.read_goals("heading", slice(None))
    pos = store.read_frames("position", 0, store.num_frames)
    heading = store.read_frames("heading", 0, store.num_frames)
    out = np.zeros(store.num_frames, dtype)
    for e in range(store.num_episodes):
        scene, _ = load_scene(str(ep["scene_id"][e]), scene_cfg)
        goal = (float(goals[e][0]), float(goals[e][1]), float(goal_headings[e]))
        s = int(ep["frame_start"][e])
        for f in range(s, s + int(ep["num_steps"][e])):
            pose = (float(pos[f, 0]), float(pos[f, 1]), float(heading[f]))
            out[f] = value(scene, pose, goal, hfov)
    return out


def goal_in_view_frames(store, view_range: float = math.inf, hfov_deg: float | None = None):
    """bool [num_frames]: the episode's goal position was in view (FOV, no wall, within range)."""

    def seen(scene, pose, goal, hfov):
        return in_view(scene, *pose, goal[0], goal[1], hfov, view_range)

    return _per_frame(store, hfov_deg, seen, bool)


def goal_overlap_frames(store) -> np.ndarray:
    """float32 [num_frames]: each frame's `view_overlap` with its episode's goal view."""
    camera_height = float((store.attrs.get("sim", {}) or {}).get("camera_height", 1.25))

    def overlap(scene, pose, goal, hfov):
        return goal_overlap(scene, *pose, *goal, hfov, camera_height)

    return _per_frame(store, None, overlap, np.float32)
