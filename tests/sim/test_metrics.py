"""SPL and SoftSPL on hand-computed paths."""

from __future__ import annotations

import numpy as np
import pytest

from ignav.sim.metrics import soft_spl, spl


@pytest.mark.parametrize(
    ("success", "geo", "path", "expect"),
    [
        (1, 4.0, 5.0, 0.8),
        (1, 4.0, 3.0, 1.0),
        (1, 4.0, 4.0, 1.0),
        (0, 4.0, 4.0, 0.0),
        (True, 2.0, 8.0, 0.25),
        (1, 0.0, 0.0, 1.0),
    ],
)
def test_spl(success, geo, path, expect):
    assert spl(success, geo, path) == pytest.approx(expect)


@pytest.mark.parametrize(
    ("final", "geo", "path", "expect"),
    [
        (1.0, 4.0, 5.0, 0.75 * 0.8),
        (0.0, 4.0, 4.0, 1.0),
        (4.0, 4.0, 0.0, 0.0),
        (6.0, 4.0, 2.0, 0.0),
        (2.0, 4.0, 3.0, 0.5),
        (0.0, 0.0, 0.0, 1.0),
    ],
)
def test_soft_spl(final, geo, path, expect):
    assert soft_spl(final, geo, path) == pytest.approx(expect)


def test_arrays():
    out = spl(np.array([1, 0, 1]), np.array([4.0, 4.0, 2.0]), np.array([5.0, 4.0, 2.0]))
    assert np.allclose(out, [0.8, 0.0, 1.0])
    out = soft_spl(np.array([1.0, 6.0]), 4.0, np.array([5.0, 2.0]))
    assert np.allclose(out, [0.6, 0.0])
    assert isinstance(spl(1, 4.0, 5.0), float)
