"""Procedural scenes: determinism, structure, config and scene id errors."""

from __future__ import annotations

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import (
    FREE,
    FURNITURE,
    WALL,
    WALL_HEIGHT,
    SceneConfig,
    make_scene,
    parse_scene_id,
    scene_from_id,
)


def test_same_seed_same_scene_bit_for_bit():
    a, b = make_scene(7), make_scene(7)
    assert a.fingerprint() == b.fingerprint()
    assert np.array_equal(a.kind, b.kind) and np.array_equal(a.wall_col, b.wall_col)
    assert make_scene(8).fingerprint() != a.fingerprint()


def test_scene_from_id_matches_make_scene():
    assert scene_from_id("gridhouse/12").fingerprint() == make_scene(12).fingerprint()
    assert make_scene(12).scene_id == "gridhouse/12"


@pytest.mark.parametrize("seed", range(6))
def test_structure(seed):
    cfg = SceneConfig()
    s = make_scene(seed, cfg)
    xmin, ymin, xmax, ymax = s.bounds
    assert (xmin, ymin) == (0.0, 0.0)
    assert (
        cfg.min_size - 0.1 <= xmax <= cfg.max_size + 0.1
        and cfg.min_size - 0.1 <= ymax <= cfg.max_size + 0.1
    )
    rooms = [r for r in s.rooms if r.kind == "room"]
    assert cfg.min_rooms <= len(rooms) <= cfg.max_rooms
    # Walled border, full-height walls, low furniture.
    assert (s.kind[0] == WALL).all() and (s.kind[-1] == WALL).all()
    assert (s.kind[:, 0] == WALL).all() and (s.kind[:, -1] == WALL).all()
    assert np.all(s.height[s.kind == WALL] == WALL_HEIGHT)
    furn = s.height[s.kind == FURNITURE]
    assert np.all(
        (furn >= cfg.furniture_height[0] - 1e-6) & (furn <= cfg.furniture_height[1] + 1e-6)
    )
    assert np.all(s.height[s.kind == FREE] == 0)
    assert len(s.doors) >= len(s.rooms) - 1
    assert (s.picture >= 0).any()


@pytest.mark.parametrize("seed", range(4))
def test_free_space_is_one_component(seed):
    nav = NavGrid(make_scene(seed))
    sizes = np.sort(nav.component_sizes)[::-1]
    # Doors connect every room; only specks (e.g. behind a block corner) may be cut off.
    assert sizes[0] >= 0.98 * sizes.sum()


def test_rooms_look_different(scene):
    cols = scene.wall_col[:, 0]
    assert len({tuple(np.round(c, 3)) for c in cols}) == len(cols)


@pytest.mark.parametrize(
    "bad", ["mp3d/17DRP5sb8fy", "gridhouse/", "gridhouse/-1", "gridhouse/abc", "", "gridhouse/1/2"]
)
def test_bad_scene_ids(bad):
    with pytest.raises(IgnavError, match="scene id"):
        parse_scene_id(bad)
    with pytest.raises(IgnavError, match="scene id"):
        scene_from_id(bad)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"min_size": 2.0},
        {"min_size": 12.0, "max_size": 10.0},
        {"min_rooms": 0},
        {"furniture_height": (0.4, 1.3)},
    ],
)
def test_bad_config(kwargs):
    with pytest.raises(IgnavError):
        SceneConfig(**kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seed(seed):
    with pytest.raises(IgnavError, match="seed"):
        make_scene(seed)


def test_sim_never_imports_torch():
    import subprocess
    import sys

    code = "import sys, ignav.sim, ignav.analysis.demo, ignav.analysis.measure, ignav.sim.topdown; print('torch' in sys.modules, 'lightning' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]


def test_rooms_at_is_room_at_per_point():
    scene = make_scene(3)
    x0, y0, x1, y1 = scene.bounds
    rng = np.random.default_rng(0)
    xs = rng.uniform(x0 - 1, x1 + 1, 500)
    ys = rng.uniform(y0 - 1, y1 + 1, 500)
    got = scene.rooms_at(xs, ys)
    # Outside the grid and on walls it is -1; the grid's own room index everywhere else.
    outside = (xs < x0) | (xs >= x1) | (ys < y0) | (ys >= y1)
    assert outside.any() and (got[outside] == -1).all()
    i, j = (ys[~outside] / scene.cell).astype(int), (xs[~outside] / scene.cell).astype(int)
    assert (got[~outside] == scene.room[i, j]).all() and (got >= 0).sum() > 100
    assert [scene.room_at(x, y) for x, y in zip(xs, ys)] == got.tolist()
