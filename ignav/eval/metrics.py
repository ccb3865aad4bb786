"""Aggregating online results: the reported per-episode values, bootstrap CIs, the failure taxonomy.

The per-episode measures themselves (Success, SPL, SoftSPL, NRNS success) are defined once, in
ignav.sim.metrics; the env reports them and rollouts copy them into their results. This module only
aggregates over episodes: percentile bootstrap confidence intervals of means, computed from a seeded
generator so a table is reproducible, and a name for why an unsuccessful episode failed.
"""

from __future__ import annotations

import itertools

import torch

from ignav.sim.metrics import success
from ignav.task import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT

# Per-episode values that an online evaluation reports (means over episodes); order = table order.
ONLINE_METRICS = (
    "success",
    "spl",
    "soft_spl",
    "nrns_success",
    "distance_to_goal",
    "collisions",
    "wall_collisions",
    "furniture_collisions",
    "episode_length",
)


def bootstrap_ci(
    values, num_resamples: int = 1000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean of `values` (nan for no values)."""
    v = torch.as_tensor(values, dtype=torch.float64).flatten()
    if v.numel() == 0:
        return float("nan"), float("nan")
    gen = torch.Generator().manual_seed(seed)
    idx = torch.randint(0, v.numel(), (num_resamples, v.numel()), generator=gen)
    means = v[idx].mean(dim=1)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = torch.quantile(means, torch.tensor([alpha, 1.0 - alpha], dtype=torch.float64))
    return float(lo), float(hi)


# Failure taxonomy for unsuccessful episodes. A premature STOP is split by its distance to the goal
# into bands whose upper edges (m) are these; the lowest band starts at the success radius.
PREMATURE_STOP_EDGES = (2.0, 5.0)


def _band_names(edges: tuple[float, ...]) -> tuple[str, ...]:
    def m(x: float) -> str:
        return f"{x:g}".replace(".", "p")

    names = [f"premature_stop_under_{m(edges[0])}m"]
    names += [f"premature_stop_{m(a)}_{m(b)}m" for a, b in itertools.pairwise(edges)]
    return (*names, f"premature_stop_over_{m(edges[-1])}m")


PREMATURE_STOP_MODES = _band_names(PREMATURE_STOP_EDGES)
FAILURE_MODES = (*PREMATURE_STOP_MODES, "missed_stop", "stuck", "oscillation", "timeout")


def premature_stop_band(distance_to_goal: float) -> str:
    """The PREMATURE_STOP_MODES name of a STOP at this distance (m): band [lower edge, upper edge)."""
    i = sum(distance_to_goal >= e for e in PREMATURE_STOP_EDGES)
    return PREMATURE_STOP_MODES[i]


def is_oscillation(
    actions,
    collided,
    window: int = 20,
    min_turns: int = 4,
    reversal_fraction: float = 0.5,
    max_moves: int = 2,
) -> bool:
    """True when the last `window` actions turn back and forth without moving.

    Precisely, among the last `window` actions (all of them when fewer): at least `min_turns` are
    turns; at least `reversal_fraction` of the consecutive pairs of turns reverse direction (left
    after right or right after left; other actions between the two turns are ignored); and at most
    `max_moves` are forward moves that did not collide (the position changes only by those).
    """
    acts = [int(a) for a in actions][-window:]
    hits = [bool(c) for c in collided][-window:]
    hits = [False] * (len(acts) - len(hits)) + hits
    turns = [a for a in acts if a in (TURN_LEFT, TURN_RIGHT)]
    if len(turns) < min_turns:
        return False
    reversals = sum(turns[i] != turns[i - 1] for i in range(1, len(turns)))
    moves = sum(a == MOVE_FORWARD and not h for a, h in zip(acts, hits))
    return reversals >= reversal_fraction * (len(turns) - 1) and moves <= max_moves


def classify_failure(
    succeeded: bool,
    called_stop: bool,
    actions,
    collided,
    *,
    distance_to_goal: float,
    min_distance_to_goal: float,
    success_distance: float,
    window: int = 20,
    stuck_fraction: float = 0.5,
) -> str | None:
    """Name why an episode failed, one of FAILURE_MODES (None on success), the first that applies:

    - `missed_stop`: at some step (the start included) the agent was within the success radius,
      `min_distance_to_goal < success_distance` (the env's success test), and it did not succeed:
      it walked on and then stopped elsewhere or ran out of steps.
    - `premature_stop_*`: it called STOP outside the success radius; the band of
      `distance_to_goal` at the STOP (`premature_stop_band`, edges PREMATURE_STOP_EDGES).
    - `stuck`: it ran to its step limit with at least `stuck_fraction` of its last `window` steps
      colliding.
    - `oscillation`: it ran to its step limit turning back and forth in place over its last
      `window` actions (`is_oscillation`).
    - `timeout`: any other run to the step limit.

    Distances are the env's geodesic distance to the goal, in metres.
    """
    if succeeded:
        return None
    if success(True, min_distance_to_goal, success_distance):
        return "missed_stop"
    if called_stop:
        return premature_stop_band(distance_to_goal)
    hits = [bool(c) for c in collided][-window:]
    if hits and sum(hits) >= stuck_fraction * len(hits):
        return "stuck"
    if is_oscillation(actions, collided, window=window):
        return "oscillation"
    return "timeout"
