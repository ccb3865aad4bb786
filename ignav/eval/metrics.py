"""Aggregating online results: the reported per-episode values, bootstrap CIs, the failure taxonomy.

The per-episode measures themselves (Success, SPL, SoftSPL, NRNS success) are defined once, in
ignav.sim.metrics; the env reports them and rollouts copy them into their results. This module only
aggregates over episodes: percentile bootstrap confidence intervals of means, computed from a seeded
generator so a table is reproducible, and a name for why an unsuccessful episode failed.
"""

from __future__ import annotations

import torch

from ignav.task import TURN_LEFT, TURN_RIGHT

# Per-episode values that an online evaluation reports (means over episodes); order = table order.
ONLINE_METRICS = (
    "success",
    "spl",
    "soft_spl",
    "nrns_success",
    "distance_to_goal",
    "collisions",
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


# Failure taxonomy for unsuccessful episodes.
FAILURE_MODES = ("early_stop", "timeout", "stuck", "oscillation")


def classify_failure(
    succeeded: bool,
    called_stop: bool,
    actions,
    collided,
    window: int = 20,
    stuck_fraction: float = 0.5,
    oscillation_fraction: float = 0.5,
) -> str | None:
    """Name why an episode failed: early_stop, stuck, oscillation or timeout (None on success).

    A STOP that did not succeed is an early stop. An episode that ran to its step limit is `stuck`
    when at least `stuck_fraction` of its last `window` steps collided, `oscillation` when at least
    `oscillation_fraction` of the turns among its last `window` actions reverse the previous turn
    (left after right or right after left, forward moves in between ignored), otherwise `timeout`.
    """
    if succeeded:
        return None
    if called_stop:
        return "early_stop"
    acts = [int(a) for a in actions][-window:]
    hits = [bool(c) for c in collided][-window:]
    if hits and sum(hits) >= stuck_fraction * len(hits):
        return "stuck"
    turns = [a for a in acts if a in (TURN_LEFT, TURN_RIGHT)]
    reversals = sum(turns[i] != turns[i - 1] for i in range(1, len(turns)))
    if len(turns) >= 4 and reversals >= oscillation_fraction * (len(turns) - 1):
        return "oscillation"
    return "timeout"
