"""Blank views: a wall filling the view is flagged, an open view of the room is not."""

from __future__ import annotations

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.render import Renderer
from ignav.sim.scenes import custom_scene
from ignav.sim.views import blank_view, flat_fraction

ROOM = custom_scene(4.0, 3.0, boxes=[(2.0, 1.0, 2.6, 1.6, 0.5)])


def test_wall_facing_view_is_blank_and_open_view_is_not():
    render = Renderer(ROOM).render
    wall = render(3.9, 2.5, 0.0)  # 0.2 m in front of the east wall, facing it
    room = render(0.3, 1.5, 0.0)  # from the west wall across the room, the box in view
    assert blank_view(wall) and flat_fraction(wall) > 0.85
    assert not blank_view(room) and flat_fraction(room) < 0.5


def test_hand_made_images():
    flat = np.full((8, 8, 3), 100, np.uint8)
    assert flat_fraction(flat) == 1.0 and blank_view(flat)
    noisy = flat.copy()
    noisy[:, :2] = 0  # a quarter of the pixels differ: still 75 % flat
    assert flat_fraction(noisy) == 0.75 and blank_view(noisy)
    noisy[:, 2] = 255  # 62.5 % flat
    assert not blank_view(noisy)
    assert flat_fraction(flat + 12) == 1.0  # a uniform shift keeps it flat
    checker = np.indices((8, 8)).sum(0) % 2 * 200
    assert not blank_view(np.repeat(checker[..., None], 3, -1).astype(np.uint8))
    with pytest.raises(IgnavError, match="RGB image"):
        flat_fraction(np.zeros((8, 8)))
