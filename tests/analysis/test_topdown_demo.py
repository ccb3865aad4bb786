"""Top-down maps and the demo entry point."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from ignav.analysis.demo import main, run_demo
from ignav.sim.scenes import custom_scene
from ignav.sim.topdown import (
    AGENT_PATH_RGB,
    GOAL_RGB,
    SHORTEST_PATH_RGB,
    START_RGB,
    WALL_RGB,
    draw_topdown,
    save_topdown,
)

ROOM = custom_scene(4.0, 3.0, boxes=[(2.0, 1.0, 3.0, 2.0, 0.5)])


def _px(img, x, y):
    h, w = img.shape[:2]
    return img[int((1 - y / 3.2) * h), int(x / 4.2 * w)]


def test_map_layout_and_overlays():
    bare = draw_topdown(ROOM, scale=30)
    assert bare.shape == (96, 126, 3) and bare.dtype == np.uint8  # 3 px per 10 cm cell
    assert tuple(_px(bare, 0.05, 1.5)) == WALL_RGB
    assert tuple(_px(bare, 2.5, 1.5)) != tuple(_px(bare, 1.0, 0.5))  # furniture differs from floor
    img = draw_topdown(
        ROOM,
        path=[(0.5, 0.5), (3.5, 0.5)],
        shortest_path=[(0.5, 2.7), (3.5, 2.7)],
        start=(0.5, 1.5, 0.0),
        goal=(3.6, 1.5),
        scale=30,
    )
    assert tuple(_px(img, 1.5, 0.5)) == AGENT_PATH_RGB
    assert tuple(_px(img, 1.5, 2.7)) == SHORTEST_PATH_RGB
    assert tuple(_px(img, 0.5, 1.5)) == START_RGB
    assert tuple(_px(img, 3.6, 1.5)) == GOAL_RGB
    # Row 0 is the top (+y): a mark near y = 2.9 lands in the upper part of the image.
    assert tuple(_px(img, 1.5, 2.7)) == tuple(img[int(0.5 / 3.2 * 96), int(1.5 / 4.2 * 126)])


def test_save_topdown(tmp_path):
    save_topdown(tmp_path / "map.png", ROOM, start=(1.0, 1.0))
    assert np.array_equal(iio.imread(tmp_path / "map.png"), draw_topdown(ROOM, start=(1.0, 1.0)))


def test_demo_writes_frames_and_map(tmp_path, capsys):
    out = run_demo(tmp_path / "demo", seed=2, path_type="straight", difficulty="easy", frames=4)
    names = sorted(p.name for p in out.iterdir())
    assert "topdown.png" in names and "goal.png" in names and "strip.png" in names
    assert sum(n.startswith("frame_") for n in names) == 4
    assert iio.imread(out / "goal.png").shape == (128, 128, 3)
    assert "success=True" in capsys.readouterr().out


def test_demo_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["--out", str(tmp_path / "d"), "--frames", "0"])
    assert err.value.code == 2 and "error:" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
