"""Online metric functions and aggregators on hand-built trajectories."""

from __future__ import annotations

import itertools
import math

import pytest
import torch

from ignav.eval.metrics import (
    BootstrapMean,
    OnlineNavMetrics,
    bootstrap_ci,
    classify_failure,
    nrns_success,
    soft_spl,
    spl,
    success,
)


def _path_length(points):
    return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def test_success_needs_stop():
    # Same final position 0.5 m from the goal: only the episode that called STOP succeeds.
    assert success([True, False], [0.5, 0.5]).tolist() == [1.0, 0.0]
    # STOP beyond the success distance fails, and the boundary is strict (< 1.0).
    assert success([True, True], [1.5, 1.0]).tolist() == [0.0, 0.0]


def test_spl_with_known_path():
    # Shortest path 2 m; the agent walked an L-shaped detour of 1.5 + 1.5 = 3 m and stopped on the goal.
    walked = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.5)]
    p = _path_length(walked)
    assert p == pytest.approx(3.0)
    assert float(spl(1.0, 2.0, p)) == pytest.approx(2.0 / 3.0)
    # A path shorter than the geodesic (numerical slack) never gives SPL > success.
    assert float(spl(1.0, 2.0, 1.9)) == pytest.approx(1.0)
    assert float(spl(0.0, 2.0, 2.0)) == 0.0


def test_soft_spl_without_stop():
    # No STOP, ended 1 m from a goal 4 m away after walking 5 m: progress 0.75, efficiency 4/5.
    assert float(soft_spl(1.0, 4.0, 5.0)) == pytest.approx(0.75 * 0.8)
    # Ending farther than the start gives zero, not negative.
    assert float(soft_spl(6.0, 4.0, 5.0)) == 0.0


def test_nrns_success_no_stop_needed():
    assert nrns_success([0.9, 1.0, 1.01]).tolist() == [1.0, 1.0, 0.0]


def test_online_metrics_aggregate():
    m = OnlineNavMetrics()
    m.update([True, False], [0.2, 3.0], [0.2, 0.5], [2.0, 4.0], [4.0, 8.0], [1, 3], [10, 100])
    m.update([True], [2.0], [1.5], [2.0], [2.0], [0], [8])
    out = m.compute()
    assert out["success"] == pytest.approx(1 / 3)
    assert out["spl"] == pytest.approx((0.5 + 0 + 0) / 3)
    assert out["nrns_success"] == pytest.approx(2 / 3)
    assert out["collisions"] == pytest.approx(4 / 3)
    assert out["episode_length"] == pytest.approx(118 / 3)
    assert out["soft_spl"] == pytest.approx((0.5 * 0.9 + 0.25 * 0.5 + 0.0) / 3)


def test_bootstrap_ci_contains_mean_and_is_seeded():
    values = torch.tensor([0.0, 1.0] * 50, dtype=torch.float64)
    lo, hi = bootstrap_ci(values, seed=3)
    assert lo < 0.5 < hi
    assert lo > 0.35 and hi < 0.65
    assert (lo, hi) == bootstrap_ci(values, seed=3)
    # Constant values give a zero-width interval.
    assert bootstrap_ci([1.0] * 10) == (1.0, 1.0)
    assert all(math.isnan(x) for x in bootstrap_ci([]))


def test_bootstrap_mean_metric():
    m = BootstrapMean(num_resamples=200)
    m.update([1.0, 0.0])
    m.update([1.0, 1.0])
    out = m.compute()
    assert out["mean"] == 0.75 and out["n"] == 4
    assert out["ci_low"] <= 0.75 <= out["ci_high"]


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
