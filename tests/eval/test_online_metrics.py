"""Aggregation of online results: bootstrap confidence intervals and the failure taxonomy.

The per-episode measures are tested where they are defined (tests/sim/test_metrics.py).
"""

from __future__ import annotations

import math

import pytest
import torch

from ignav.eval.metrics import bootstrap_ci, classify_failure


def test_bootstrap_ci_contains_mean_and_is_seeded():
    values = torch.tensor([0.0, 1.0] * 50, dtype=torch.float64)
    lo, hi = bootstrap_ci(values, seed=3)
    assert lo < 0.5 < hi
    assert lo > 0.35 and hi < 0.65
    assert (lo, hi) == bootstrap_ci(values, seed=3)
    # Constant values give a zero-width interval.
    assert bootstrap_ci([1.0] * 10) == (1.0, 1.0)
    assert all(math.isnan(x) for x in bootstrap_ci([]))


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        ({"succeeded": True, "called_stop": True, "actions": [1, 0], "collided": [0, 0]}, None),
        (
            {"succeeded": False, "called_stop": True, "actions": [1, 0], "collided": [0, 0]},
            "early_stop",
        ),
        (
            {"succeeded": False, "called_stop": False, "actions": [1] * 30, "collided": [1] * 30},
            "stuck",
        ),
        (
            {
                "succeeded": False,
                "called_stop": False,
                "actions": [2, 3] * 15,
                "collided": [0] * 30,
            },
            "oscillation",
        ),
        (
            # Left, forward, right, forward...: reversals with moves in between still oscillate.
            {
                "succeeded": False,
                "called_stop": False,
                "actions": [2, 1, 3, 1] * 8,
                "collided": [0] * 32,
            },
            "oscillation",
        ),
        (
            {
                "succeeded": False,
                "called_stop": False,
                "actions": [1, 1, 2] * 10,
                "collided": [0] * 30,
            },
            "timeout",
        ),
    ],
)
def test_failure_taxonomy(kw, expected):
    assert classify_failure(**kw) == expected
