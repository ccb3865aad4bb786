"""A goal tracker: where the goal stands in the agent's frame between a localiser's fixes.

After a confident fix the tracker keeps the goal's position (x forward, y left, metres) and the
goal camera's heading relative to the agent's in the agent's own frame by its own actions: a forward step that did not collide moves the goal back by
`forward_step`, a turn rotates it by the opposite angle, a collided step or a STOP changes nothing
(GridHouse does not slide). Later fixes are averaged in, weighted by confidence over squared range
(near views locate better; headings as a weighted circular mean), and a fix farther from the track than `gate_m` plus `gate_rel` of its
range is an outlier. A track that no fix has confirmed for `forget_steps` steps is dropped.
Batched over B slots (one per environment), numpy only.

Fixes that wait for an agreeing one (candidates, carried by the agent's moves exactly like the
track, for `candidate_steps` steps; a later fix agrees when it lands within the gate of a
candidate that has since moved or turned: another view, not the same image again after a bump):
- `reacquire` (default off): an outlier is kept as a candidate, and a second outlier that agrees
  with it replaces the track with the two fused (one wrong fix taken in no longer holds the track
  against the right ones until it is forgotten); off: outliers are ignored.
- `weak_confidence` (None: off): a weak fix (confidence in [`weak_confidence`, `min_confidence`))
  on an untracked slot does not start a track; it waits, and a later fix (weak or strong) that
  agrees with it makes the two the track. Such a track is provisional until a strong fix confirms
  it: a strong fix outside its gate replaces it. With `weak_confirms` a weak fix inside an existing
  track's gate is taken in and confirms it (for `forget_steps` and the tracking stop).
With both off this is the tracker without candidates, step for step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ignav.errors import IgnavError
from ignav.localize.base import GoalEstimate
from ignav.sim.agent import FORWARD_STEP, TURN_ANGLE
from ignav.task import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT

# the per-slot arrays of temporal confirmation (besides the track's own)
_CANDIDATE_STATE = ("cand_xy", "cand_heading", "cand_weight", "cand_age", "cand_moved", "strong")


@dataclass(frozen=True)
class TrackerConfig:
    """min_confidence: a fix counts from this confidence on; gate_m, gate_rel: the outlier gate;
    forget_steps: steps without a confirming fix after which the track is dropped;
    weak_confidence: a weak fix's lowest confidence (None: weak fixes are ignored);
    candidate_steps: steps a waiting fix stays a candidate for an agreeing one;
    weak_confirms: a weak fix inside an existing track's gate confirms it;
    reacquire: fixes outside the track's gate wait as candidates too, and two that agree replace
    the track."""

    min_confidence: float = 0.1
    gate_m: float = 0.75
    gate_rel: float = 0.25
    forget_steps: int = 40
    forward_step: float = FORWARD_STEP
    turn_rad: float = TURN_ANGLE
    hfov_deg: float = 90.0
    weak_confidence: float | None = None
    candidate_steps: int = 5
    weak_confirms: bool = False
    reacquire: bool = False

    @property
    def confirming(self) -> bool:
        """Candidates are kept (weak fixes, or with `reacquire` fixes outside the track's gate)."""
        return self.weak_confidence is not None or self.reacquire

    @classmethod
    def from_settings(cls, settings) -> TrackerConfig:
        """The config of `eval.tracking`'s settings (a mapping; missing keys keep the defaults)."""
        kinds = {
            "min_confidence": float,
            "forget_steps": int,
            "weak_confidence": float,
            "candidate_steps": int,
            "weak_confirms": bool,
            "reacquire": bool,
        }
        return cls(
            **{
                k: None if settings[k] is None else kind(settings[k])
                for k, kind in kinds.items()
                if k in settings
            }
        )

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_confidence <= 1.0:
            raise IgnavError(
                f"tracker.min_confidence must lie in [0, 1], got {self.min_confidence!r}"
            )
        if self.gate_m < 0 or self.gate_rel < 0:
            raise IgnavError(f"tracker gates must be >= 0, got {self.gate_m!r}, {self.gate_rel!r}")
        if not (isinstance(self.forget_steps, int) and self.forget_steps >= 1):
            raise IgnavError(
                f"tracker.forget_steps must be an integer >= 1, got {self.forget_steps!r}"
            )
        weak = self.weak_confidence
        if weak is not None and not 0.0 <= weak <= self.min_confidence:
            raise IgnavError(
                f"tracker.weak_confidence must lie in [0, min_confidence={self.min_confidence:g}] "
                f"or be null (off), got {weak!r}"
            )
        if not (isinstance(self.candidate_steps, int) and self.candidate_steps >= 1):
            raise IgnavError(
                f"tracker.candidate_steps must be an integer >= 1, got {self.candidate_steps!r}"
            )


class GoalTracker:
    """Tracks B goals, one per slot; `reset`, then per step `move` (the actions taken) and
    `update` (the localiser's estimate of the new views). Each call may name the slots it is
    about (`slots`, indices; default all); `ensure` makes room for more slots."""

    def __init__(self, batch: int, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.xy = np.zeros((batch, 2))  # goal position in the agent's frame
        self.heading = np.zeros(batch)  # the goal camera's heading relative to the agent's
        self.weight = np.zeros(batch)  # accumulated fix weight; 0: no track
        self.since_fix = np.zeros(batch, np.int64)  # steps since the last fix that confirmed it
        # candidates (fixes waiting for an agreeing one), K per slot: weight 0 is an empty one
        k = self.config.candidate_steps + 1
        self.cand_xy = np.zeros((batch, k, 2))
        self.cand_heading = np.zeros((batch, k))
        self.cand_weight = np.zeros((batch, k))
        self.cand_age = np.zeros((batch, k), np.int64)  # steps since the fix
        self.cand_moved = np.zeros((batch, k), bool)  # the agent moved or turned since
        self.strong = np.zeros(batch, bool)  # a strong fix supports the track (else provisional)

    def ensure(self, batch: int) -> None:
        """Room for `batch` slots (new ones untracked)."""
        extra = batch - len(self.weight)
        if extra > 0:
            self.xy = np.concatenate([self.xy, np.zeros((extra, 2))])
            self.heading = np.concatenate([self.heading, np.zeros(extra)])
            self.weight = np.concatenate([self.weight, np.zeros(extra)])
            self.since_fix = np.concatenate([self.since_fix, np.zeros(extra, np.int64)])
            for name in _CANDIDATE_STATE:
                a = getattr(self, name)
                setattr(self, name, np.concatenate([a, np.zeros((extra, *a.shape[1:]), a.dtype)]))

    def _sel(self, slots) -> np.ndarray:
        return np.arange(len(self.weight)) if slots is None else np.asarray(slots, np.int64)

    @property
    def tracked(self) -> np.ndarray:
        """bool [B]: the slot has a track."""
        return self.weight > 0

    def reset(self, slots=None) -> None:
        """Drop the tracks of `slots` (all by default), e.g. at an episode start."""
        sel = slice(None) if slots is None else np.asarray(slots)
        self.xy[sel] = 0.0
        self.heading[sel] = 0.0
        self.weight[sel] = 0.0
        self.since_fix[sel] = 0
        self.strong[sel] = False
        self._drop_candidates(sel)

    def _drop_candidates(self, sel) -> None:
        self.cand_xy[sel] = 0.0
        self.cand_heading[sel] = 0.0
        self.cand_weight[sel] = 0.0
        self.cand_age[sel] = 0
        self.cand_moved[sel] = False

    def move(self, actions, collided, slots=None) -> None:
        """Carry the tracks of `slots` through the actions just taken (action ids, collided)."""
        idx = self._sel(slots)
        actions = np.asarray(actions)
        collided = np.asarray(collided, bool)
        fwd = idx[(actions == MOVE_FORWARD) & ~collided]
        self.xy[fwd, 0] -= self.config.forward_step
        confirming = self.config.confirming  # candidates are carried only when they are kept
        if confirming:
            self.cand_xy[fwd, :, 0] -= self.config.forward_step
        moved = [fwd]
        for action, sign in ((TURN_LEFT, -1.0), (TURN_RIGHT, 1.0)):
            m = idx[actions == action]
            if len(m):
                a = sign * self.config.turn_rad
                c, s = math.cos(a), math.sin(a)
                x, y = self.xy[m, 0].copy(), self.xy[m, 1].copy()
                self.xy[m, 0] = c * x - s * y
                self.xy[m, 1] = s * x + c * y
                self.heading[m] = np.arctan2(
                    np.sin(self.heading[m] + a), np.cos(self.heading[m] + a)
                )
                if confirming:
                    x, y = self.cand_xy[m, :, 0].copy(), self.cand_xy[m, :, 1].copy()
                    self.cand_xy[m, :, 0] = c * x - s * y
                    self.cand_xy[m, :, 1] = s * x + c * y
                    h = self.cand_heading[m] + a
                    self.cand_heading[m] = np.arctan2(np.sin(h), np.cos(h))
                    moved.append(m)
        tracked = idx[self.tracked[idx]]
        self.since_fix[tracked] += 1
        self.reset(tracked[self.since_fix[tracked] > self.config.forget_steps])
        if confirming:
            self.cand_moved[np.concatenate(moved)] = True
            self.cand_age[idx] += 1
            expired = self.cand_age[idx] > self.config.candidate_steps
            self.cand_weight[idx] = np.where(expired, 0.0, self.cand_weight[idx])

    def update(self, estimate: GoalEstimate, slots=None) -> np.ndarray:
        """Take in the fixes of `estimate` (one row per slot of `slots`); bool per row: the slots
        whose track a fix started or confirmed."""
        cfg = self.config
        idx = self._sel(slots)
        conf = np.asarray(estimate.confidence, np.float64)
        rng = np.asarray(estimate.range, np.float64)
        fix = (conf >= max(cfg.min_confidence, 1e-12)) & np.isfinite(rng)
        bear = np.asarray(estimate.bearing, np.float64)
        q = np.stack([rng * np.cos(bear), rng * np.sin(bear)], 1)
        w = np.where(fix, conf / np.maximum(np.nan_to_num(rng), 0.5) ** 2, 0.0)
        gate = cfg.gate_m + cfg.gate_rel * np.nan_to_num(rng)
        within = np.linalg.norm(np.nan_to_num(q) - self.xy[idx], axis=1) <= gate
        take = fix & (~self.tracked[idx] | within)
        if cfg.confirming:
            take, w = self._confirm(idx, take, fix, conf, rng, q, estimate.heading, gate, within)
        t = idx[take]
        total = self.weight[t] + w[take]
        self.xy[t] = (self.xy[t] * self.weight[t, None] + q[take] * w[take, None]) / total[:, None]
        h, old = np.asarray(estimate.heading, np.float64)[take], self.heading[t]
        self.heading[t] = np.arctan2(
            self.weight[t] * np.sin(old) + w[take] * np.sin(h),
            self.weight[t] * np.cos(old) + w[take] * np.cos(h),
        )
        self.weight[t] = total
        self.since_fix[t] = 0
        return take

    def _confirm(self, idx, take, fix, conf, rng, q, heading, gate, inlier):
        """Temporal confirmation (the module docstring): seeds the slots whose fix agrees with a
        candidate with that candidate (the fusion then adds the fix), keeps the other waiting
        fixes as candidates, drops the candidates of every slot whose track started or was
        replaced; returns `take` with the fixes that are taken in, and every fix's weight.
        `gate`, `inlier`: each fix's gate and whether it lies within it of the track."""
        cfg = self.config
        lo = cfg.min_confidence if cfg.weak_confidence is None else cfg.weak_confidence
        weak = (conf >= max(lo, 1e-12)) & ~fix & np.isfinite(rng)
        w = np.where(fix | weak, conf / np.maximum(np.nan_to_num(rng), 0.5) ** 2, 0.0)
        was = self.tracked[idx]
        # a strong fix outside a provisional track's gate replaces it
        replace = fix & was & ~inlier & ~self.strong[idx]
        self.reset(idx[replace])
        take = take | replace
        was = was & ~replace
        if cfg.weak_confirms:
            take = take | (weak & was & inlier)
        fresh = (fix | weak) & ~was
        contrary = (fix | weak) & was & ~inlier if cfg.reacquire else np.zeros_like(was)
        gaps = np.linalg.norm(self.cand_xy[idx] - np.nan_to_num(q)[:, None], axis=2)
        ok = (self.cand_weight[idx] > 0) & self.cand_moved[idx] & (gaps <= gate[:, None])
        agree = (fresh | contrary) & ok.any(1)
        rows = np.flatnonzero(agree)
        best = np.where(ok, gaps, np.inf).argmin(1)[rows]
        s = idx[rows]
        seed = self.cand_xy[s, best], self.cand_heading[s, best], self.cand_weight[s, best]
        self.reset(s)  # a contrary pair replaces the track
        self.xy[s], self.heading[s], self.weight[s] = seed
        take = take | agree
        for r in np.flatnonzero(((weak & ~was) | contrary) & ~agree):
            slot = idx[r]
            free = self.cand_weight[slot] <= 0
            j = int(np.argmax(free)) if free.any() else int(np.argmax(self.cand_age[slot]))
            self.cand_xy[slot, j] = q[r]
            self.cand_heading[slot, j] = np.asarray(heading, np.float64)[r]
            self.cand_weight[slot, j] = w[r]
            self.cand_age[slot, j] = 0
            self.cand_moved[slot, j] = False
        self._drop_candidates(idx[take & ~was])
        self.strong[idx[take & fix]] = True
        return take, w

    def goal(self) -> GoalEstimate:
        """The tracked goal as an estimate: in_view 1 where it is tracked inside the field of view
        (occlusion unknown), bearing, range (NaN: none), confidence (1 at a fix, falling linearly
        to 0 at `forget_steps`)."""
        t = self.tracked
        bearing = np.where(t, np.arctan2(self.xy[:, 1], self.xy[:, 0]), 0.0)
        ahead = np.abs(bearing) <= math.radians(self.config.hfov_deg) / 2
        return GoalEstimate(
            in_view=(t & ahead).astype(np.float64),
            bearing=bearing,
            range=np.where(t, np.hypot(self.xy[:, 0], self.xy[:, 1]), np.nan),
            confidence=np.where(t, 1.0 - self.since_fix / (self.config.forget_steps + 1), 0.0),
            heading=np.where(t, self.heading, 0.0),
        )

    def stop(self, radius: float, confirmed_within: int, slots=None) -> np.ndarray:
        """bool per slot of `slots`: the `eval.stop=tracking` rule, the tracked goal within
        `radius` m and confirmed by a fix within the last `confirmed_within` steps."""
        idx = self._sel(slots)
        near = np.hypot(self.xy[idx, 0], self.xy[idx, 1]) <= radius
        return self.tracked[idx] & near & (self.since_fix[idx] <= confirmed_within)


def replay(
    estimates: GoalEstimate,
    episode_index,
    actions,
    collided,
    config: TrackerConfig | None = None,
) -> GoalEstimate:
    """The tracked goal at every frame of stored episodes (frames in episode order): at each
    frame the track is first carried through the previous frame's action (`collided`: it was
    blocked), then takes in that frame's estimate, as the agent's tracker does online. Episodes
    are stepped side by side, one slot each."""
    episode_index = np.asarray(episode_index, np.int64)
    actions, collided = np.asarray(actions), np.asarray(collided, bool)
    n = len(episode_index)
    starts = np.flatnonzero(np.r_[True, episode_index[1:] != episode_index[:-1]])
    lengths = np.diff(np.r_[starts, n])
    tracker = GoalTracker(len(starts), config)
    out = {f: np.zeros(n) for f in GoalEstimate.__dataclass_fields__}
    for t in range(int(lengths.max()) if n else 0):
        live = np.flatnonzero(lengths > t)
        frame = starts[live] + t
        if t > 0:
            tracker.move(actions[frame - 1], collided[frame - 1], live)
        tracker.update(estimates.take(frame), live)
        goal = tracker.goal().take(live)
        for f in out:
            out[f][frame] = getattr(goal, f)
    return GoalEstimate(**out)
