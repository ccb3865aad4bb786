"""Frames (64x64), goal images, episode index, in-view bit and bearing of a store; cached as .npz."""

import math
import os

import numpy as np
import torch
import torch.nn.functional as F

from ignav.data.goal_view import goal_in_view_frames
from ignav.data.store import TrajectoryStore
from ignav.sim.step_inputs import goal_pose


def small(x):
    t = torch.from_numpy(x).permute(0, 3, 1, 2).float()
    return F.avg_pool2d(t, 2).round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()


def frame_labels(st):
    """(goal in view [N], episode index [N], goal bearing [N] in radians) of a store's frames."""
    seen = goal_in_view_frames(st)
    ep = st.read_frames("episode_index", 0, st.num_frames)
    pos = st.read_frames("position", 0, st.num_frames)
    hd = st.read_frames("heading", 0, st.num_frames)
    gp = st.read_goals("position", slice(None))[ep]
    gh = st.read_goals("heading", slice(None))[ep]
    p = goal_pose(pos[:, 0], pos[:, 1], hd, gp[:, 0], gp[:, 1], gh)
    return seen, ep, np.arctan2(p[:, 4], p[:, 3])


def bin_labels(seen, b, bins, hfov=math.pi / 2):
    """0 for a frame whose goal is out of view, else 1 + the bearing's bin (of `bins` across the view)."""
    w = hfov / bins
    return np.where(seen, 1 + np.clip(np.floor((b + hfov / 2) / w), 0, bins - 1).astype(int), 0)


def load(path, stride, cache):
    if os.path.exists(cache):
        d = np.load(cache)
        return [d[k] for k in ("imgs", "goals", "ep", "seen", "bearing")]
    st = TrajectoryStore.open(path)
    seen, ep, b = frame_labels(st)
    keep = np.arange(0, st.num_frames, stride)
    imgs = np.concatenate(
        [
            small(st.read_frames("rgb", lo, min(lo + 4096, st.num_frames)))
            for lo in range(0, st.num_frames, 4096)
        ]
    )[keep]
    goals = small(st.read_goals("rgb", slice(None)))
    out = dict(
        imgs=imgs, goals=goals, ep=ep[keep], seen=seen[keep], bearing=b[keep].astype(np.float32)
    )
    np.savez(cache, **out)
    return [out[k] for k in ("imgs", "goals", "ep", "seen", "bearing")]
