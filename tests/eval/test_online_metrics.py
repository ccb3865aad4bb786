"""Aggregation of online results: bootstrap confidence intervals and the failure taxonomy.

The per-episode measures are tested where they are defined (tests/sim/test_metrics.py).
"""

from __future__ import annotations

import math

import pytest
import torch

from ignav.eval.metrics import (
    PREMATURE_STOP_EDGES,
    PREMATURE_STOP_MODES,
    bootstrap_ci,
    classify_failure,
    is_oscillation,
)


def test_bootstrap_ci_contains_mean_and_is_seeded():
    values = torch.tensor([0.0, 1.0] * 50, dtype=torch.float64)
    lo, hi = bootstrap_ci(values, seed=3)
    assert lo < 0.5 < hi
    assert lo > 0.35 and hi < 0.65
    assert (lo, hi) == bootstrap_ci(values, seed=3)
    # Constant values give a zero-width interval.
    assert bootstrap_ci([1.0] * 10) == (1.0, 1.0)
    assert all(math.isnan(x) for x in bootstrap_ci([]))


# The distances of an episode that never came near the goal (success radius 1 m).
FAR = {"distance_to_goal": 3.0, "min_distance_to_goal": 2.5, "success_distance": 1.0}


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        (
            {"succeeded": True, "called_stop": True, "actions": [1, 0], "collided": [0, 0]}
            | FAR
            | {"distance_to_goal": 0.5, "min_distance_to_goal": 0.5},
            None,
        ),
        # STOP outside the radius: the band of the distance at the STOP, [lower, upper) edges.
        *[
            (
                {"succeeded": False, "called_stop": True, "actions": [1, 0], "collided": [0, 0]}
                | {"distance_to_goal": d, "min_distance_to_goal": d, "success_distance": 1.0},
                mode,
            )
            for d, mode in [
                (1.0, "premature_stop_under_2m"),
                (1.99, "premature_stop_under_2m"),
                (2.0, "premature_stop_2_5m"),
                (4.5, "premature_stop_2_5m"),
                (5.0, "premature_stop_over_5m"),
                (12.0, "premature_stop_over_5m"),
            ]
        ],
        # Came within 0.8 m, walked on, stopped 3 m away: the stop there was missed.
        (
            {"succeeded": False, "called_stop": True, "actions": [1, 1, 0], "collided": [0] * 3}
            | FAR
            | {"min_distance_to_goal": 0.8},
            "missed_stop",
        ),
        # ... or ran out of steps (the radius is exclusive, as the env's success test).
        (
            {"succeeded": False, "called_stop": False, "actions": [1] * 30, "collided": [0] * 30}
            | FAR
            | {"min_distance_to_goal": 0.99},
            "missed_stop",
        ),
        (
            {"succeeded": False, "called_stop": False, "actions": [1] * 30, "collided": [0] * 30}
            | FAR
            | {"min_distance_to_goal": 1.0},
            "timeout",
        ),
        (
            {"succeeded": False, "called_stop": False, "actions": [1] * 30, "collided": [1] * 30}
            | FAR,
            "stuck",
        ),
        (
            {"succeeded": False, "called_stop": False, "actions": [2, 3] * 15, "collided": [0] * 30}
            | FAR,
            "oscillation",
        ),
        (
            {
                "succeeded": False,
                "called_stop": False,
                "actions": [1, 1, 2] * 10,
                "collided": [0] * 30,
            }
            | FAR,
            "timeout",
        ),
    ],
)
def test_failure_taxonomy(kw, expected):
    assert classify_failure(**kw) == expected


def test_premature_stop_bands_follow_the_edges():
    assert len(PREMATURE_STOP_MODES) == len(PREMATURE_STOP_EDGES) + 1
    assert PREMATURE_STOP_MODES == (
        "premature_stop_under_2m",
        "premature_stop_2_5m",
        "premature_stop_over_5m",
    )


L, R, F = 2, 3, 1


@pytest.mark.parametrize(
    ("actions", "collided", "expected"),
    [
        ([L, R] * 10, None, True),  # pure left/right alternation in place
        ([F] * 40 + [L, R] * 10, None, True),  # only the last 20 actions count
        ([L, R] * 10 + [F] * 3, None, False),  # 3 forward moves in the window: it moves
        ([L, R, F] * 7, None, False),  # left, right, forward...: a wiggle that walks on
        ([L, F, R, F] * 5, [0, 1] * 10, True),  # the forward moves all collide: no movement
        ([L, F, R, F, F] * 4, None, False),
        ([L, L, L, L, R] * 4, None, False),  # 7 reversals in 19 turn pairs: fewer than half
        ([L, L, R, R] * 5, None, False),  # 9 in 19: still fewer than half
        ([L, R, R] * 6, None, True),  # 11 reversals in 17 pairs
        ([L, R, L], None, False),  # fewer than 4 turns
    ],
)
def test_oscillation_on_hand_made_sequences(actions, collided, expected):
    collided = [0] * len(actions) if collided is None else collided
    assert is_oscillation(actions, collided) == expected
