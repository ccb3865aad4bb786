"""Success, SPL, SoftSPL and NRNS success (defined once, in ignav.sim.metrics) on hand-computed cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ignav.sim.metrics import nrns_success, soft_spl, spl, success


@pytest.mark.parametrize(
    ("success_", "geo", "path", "expect"),
    [
        (1, 4.0, 5.0, 0.8),
        (1, 4.0, 3.0, 1.0),  # a path shorter than the geodesic (numerical slack) never gives > S
        (1, 4.0, 4.0, 1.0),
        (0, 4.0, 4.0, 0.0),
        (True, 2.0, 8.0, 0.25),
        (1, 0.0, 0.0, 1.0),  # l = p = 0: started at the goal, never moved: efficiency 1
        (1, 0.0, 0.5, 0.0),  # l = 0, p > 0: 0 / p
        (0, 0.0, 0.0, 0.0),
    ],
)
def test_spl(success_, geo, path, expect):
    assert spl(success_, geo, path) == pytest.approx(expect)


def test_spl_with_known_path():
    # Shortest path 2 m; the agent walked an L-shaped detour of 1.5 + 1.5 = 3 m and stopped on the goal.
    walked = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.5)]
    p = sum(math.dist(a, b) for a, b in itertools.pairwise(walked))
    assert p == pytest.approx(3.0)
    assert spl(1.0, 2.0, p) == pytest.approx(2.0 / 3.0)


@pytest.mark.parametrize(
    ("final", "geo", "path", "expect"),
    [
        (1.0, 4.0, 5.0, 0.75 * 0.8),  # no STOP needed: progress 0.75, efficiency 4/5
        (0.0, 4.0, 4.0, 1.0),
        (4.0, 4.0, 0.0, 0.0),
        (6.0, 4.0, 2.0, 0.0),  # ending farther than the start gives zero, not negative
        (2.0, 4.0, 3.0, 0.5),
        (0.0, 0.0, 0.0, 1.0),  # l = p = 0 and d_T = 0: progress 1, efficiency 1
        (0.5, 0.0, 0.0, 0.0),  # l = 0, d_T > 0: progress 0
    ],
)
def test_soft_spl(final, geo, path, expect):
    assert soft_spl(final, geo, path) == pytest.approx(expect)


def test_success_needs_stop_and_a_strict_radius():
    # Same final position 0.5 m from the goal: only the episode that called STOP succeeds.
    assert success(True, 0.5) == 1.0 and success(False, 0.5) == 0.0
    # STOP beyond the success distance fails, and the boundary is strict (< 1.0).
    assert success(True, 1.5) == 0.0 and success(True, 1.0) == 0.0
    assert success(True, 1.0, success_distance=1.5) == 1.0
    assert success(np.array([True, False, True]), np.array([0.2, 0.2, 3.0])).tolist() == [1, 0, 0]


def test_nrns_success_needs_no_stop_and_includes_the_radius():
    assert [nrns_success(d) for d in (0.9, 1.0, 1.01)] == [1.0, 1.0, 0.0]
    assert nrns_success(np.array([0.9, 1.0, 1.01]), radius=0.95).tolist() == [1.0, 0.0, 0.0]


def test_arrays():
    out = spl(np.array([1, 0, 1]), np.array([4.0, 4.0, 2.0]), np.array([5.0, 4.0, 2.0]))
    assert np.allclose(out, [0.8, 0.0, 1.0])
    out = soft_spl(np.array([1.0, 6.0]), 4.0, np.array([5.0, 2.0]))
    assert np.allclose(out, [0.6, 0.0])
    assert isinstance(spl(1, 4.0, 5.0), float) and isinstance(success(True, 0.1), float)
