"""Ray caster: determinism, distinct views, field of view, depth, sizes."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.render import Renderer
from ignav.sim.scenes import custom_scene, make_scene


def _room_centre(scene, k):
    r = scene.rooms[k]
    return ((r.x0 + r.x1) / 2 * scene.cell + 0.01, (r.y0 + r.y1) / 2 * scene.cell + 0.01)


def test_output_types(scene):
    r = Renderer(scene)
    x, y = _room_centre(scene, 0)
    rgb, depth = r.render(x, y, 0.0), r.render_depth(x, y, 0.0)
    assert rgb.shape == (128, 128, 3) and rgb.dtype == np.uint8
    assert depth.shape == (128, 128) and depth.dtype == np.float32
    assert np.isfinite(depth).all() and depth.min() > 0
    rgb2, depth2 = r.render_rgbd(x, y, 0.0)
    assert np.array_equal(rgb, rgb2) and np.array_equal(depth, depth2)
    assert rgb.std() > 10  # textured, not a flat fill


def test_same_pose_same_image(scene):
    x, y = _room_centre(scene, 1)
    a = Renderer(scene).render(x, y, 1.0)
    b = Renderer(make_scene(1)).render(x, y, 1.0)
    assert np.array_equal(a, b)


def test_different_rooms_differ(scene):
    r = Renderer(scene)
    views = [r.render(*_room_centre(scene, k), 0.0).astype(int) for k in range(len(scene.rooms))]
    for a in range(len(views)):
        for b in range(a + 1, len(views)):
            assert np.abs(views[a] - views[b]).mean() > 5


def test_configurable_size_and_fov(scene):
    r = Renderer(scene, width=64, height=48, hfov_deg=60.0)
    assert r.render(*_room_centre(scene, 0), 0.0).shape == (48, 64, 3)
    with pytest.raises(IgnavError):
        Renderer(scene, width=0)
    with pytest.raises(IgnavError):
        Renderer(scene, hfov_deg=180.0)
    with pytest.raises(IgnavError):
        Renderer(scene, camera_height=3.0)
    for bad in ({"width": -64, "height": -64}, {"hfov_deg": "90"}, {"camera_height": None}):
        with pytest.raises(IgnavError):
            Renderer(scene, **bad)


def test_depth_of_a_wall_straight_ahead():
    # Interior x in [0.1, 6.1]: looking along +x from x = 1.0 the far wall is 5.1 m away.
    r = Renderer(custom_scene(6.0, 4.0), width=32, height=32)
    d = r.render_depth(1.0, 2.05, 0.0)
    # Wall rows: 16 -+ 1.25 * 16 / 5.1 = 12.1..19.9; perpendicular depth is the same across the wall.
    assert np.allclose(d[13:19, 11:21], 5.1, atol=1e-4)
    # The floor just below the image centre is farther than the bottom rows.
    assert d[-1, 16] < d[17, 16]


def _pillar_scene(cx, cy):
    return custom_scene(6.0, 6.0, walls=[(cx - 0.1, cy - 0.1, cx + 0.1, cy + 0.1)])


@pytest.mark.parametrize(("side", "col"), [(1, 0), (-1, -1)])
def test_fov_edges_at_plus_minus_45_degrees(side, col):
    # A 20 cm pillar centred at bearing +-45 deg (2 m ahead, 2 m aside) shows in the edge column.
    cam = (1.0, 3.0)
    row = 60  # just above the horizon: only walls and pillars are there
    empty = Renderer(custom_scene(6.0, 6.0)).render_depth(*cam, 0.0)[row]
    near = Renderer(_pillar_scene(3.0, 3.0 + 2 * side)).render_depth(*cam, 0.0)[row]
    assert near[col] < 2.0 < empty[col] - 0.5  # the pillar's front face is 1.9 m ahead
    inner = 6 if col == 0 else -7  # 6 columns (4 deg) inside the edge: background wall again
    assert near[inner] == empty[inner]
    # Turn the pillar 5 degrees further out of view: no column sees it any more.
    a = math.radians(45 + 5) * side
    far = Renderer(_pillar_scene(1.0 + 2.83 * math.cos(a), 3.0 + 2.83 * math.sin(a))).render_depth(
        *cam, 0.0
    )
    assert np.array_equal(far[row], empty)


def test_sees_over_furniture():
    # A 0.5 m block 1.5 m ahead hides the floor and the lower wall, not the wall above it.
    box = custom_scene(6.0, 4.0, boxes=[(2.5, 1.0, 3.0, 3.0, 0.5)])
    d = Renderer(box, width=64, height=64).render_depth(1.0, 2.05, 0.0)
    centre = d[:, 32]
    # f = 32 px, horizon row 32. Wall at 5.1 m: rows 32 -+ 1.25 * 32 / 5.1 = 24.2..39.8.
    assert np.allclose(centre[25:33], 5.1, atol=1e-3)  # wall above the block stays visible
    # Block side at 1.5 m: heights 0.5..0 -> rows 32 + 0.75 * 32 / 1.5 = 48 .. 58.7.
    assert np.allclose(centre[48:58], 1.5, atol=1e-4)
    # Block top from 1.5 m to 2.0 m: rows 44..47; then floor between top and wall: rows 40..43.
    assert ((centre[44:48] > 1.5) & (centre[44:48] < 2.0)).all()
    assert ((centre[40:44] > 2.0) & (centre[40:44] < 5.1)).all()


def test_images_identical_across_processes(scene):
    x, y = _room_centre(scene, 0)
    code = (
        "import hashlib; from ignav.sim.scenes import make_scene; from ignav.sim.render import Renderer; "
        f"s = make_scene(1); print(s.fingerprint(), hashlib.sha256(Renderer(s).render({x!r}, {y!r}, 0.5).tobytes()).hexdigest())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    import hashlib

    assert out == [
        scene.fingerprint(),
        hashlib.sha256(Renderer(scene).render(x, y, 0.5).tobytes()).hexdigest(),
    ]
