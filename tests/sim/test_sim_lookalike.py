"""Look-alike views of a goal image (ignav.sim.lookalike), on hand-built one-room scenes."""

import functools
import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.episodes import Episode
from ignav.sim.lookalike import (
    GoalLookalikes,
    LookalikeConfig,
    descriptor,
    facing_distance,
    goal_lookalikes,
    grid_positions,
    render_scene_views,
)
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import custom_scene

# 0.2 m grid offset by 0.1 m: the 6 m room (interior 0.1-6.1 m) is sampled symmetrically, and the
# goal at (1.5, 3.1) facing west (the wall 1.4 m ahead) stands on a grid point. Its mirror image,
# (4.7, 3.1) facing east, is 3.2 m away.
CFG = LookalikeConfig(spacing=0.2, side=8, image_size=32)
GOAL = Episode(
    "e", "custom/room", (3.1, 3.1), 0.0, (1.5, 3.1), math.pi, 3.0, 3.0, "straight", "easy"
)


@functools.cache
def _measure(boxes=()):
    scene = custom_scene(6.0, 6.0, boxes=boxes)
    nav = NavGrid(scene)
    views = render_scene_views(scene, nav, CFG)
    return views, goal_lookalikes(GOAL, scene, nav, views, CFG)


def test_descriptor_is_the_block_mean():
    img = np.zeros((4, 4, 3), np.uint8)
    img[:2, :2] = 200  # top-left block
    img[2:, 2:, 1] = 100  # bottom-right block, green only
    d = descriptor(img, 2).reshape(2, 2, 3)
    assert d[0, 0].tolist() == [200, 200, 200]
    assert d[1, 1].tolist() == [0, 100, 0]
    assert d[0, 1].tolist() == d[1, 0].tolist() == [0, 0, 0]
    with pytest.raises(IgnavError, match="does not split into 3x3 blocks"):
        descriptor(img, 3)


def test_facing_distance_is_the_wall_ahead():
    renderer = Renderer(custom_scene(6.0, 6.0), 32, 32, 90.0)
    # the west wall's face is at x = 0.1 m: 1.4 m ahead of the goal pose
    assert facing_distance(renderer.render_depth(1.5, 3.1, math.pi)) == pytest.approx(1.4, abs=0.02)


def test_grid_positions_stay_on_free_space_of_the_room():
    nav = NavGrid(custom_scene(6.0, 6.0))
    xy = grid_positions(nav, 0.2)
    assert all(nav.is_free(x, y) for x, y in xy)
    assert np.allclose(np.sort(np.unique(xy[:, 0]))[:2] % 0.2, 0.1, atol=1e-9)  # offset half a step


def test_a_mirror_symmetric_room_has_the_goal_view_at_its_mirror_place():
    views, g = _measure()
    # the best reference is the goal pose itself (a grid view), up to the descriptor's rounding
    assert views.xy[g.strict_index[0]].tolist() == pytest.approx([1.5, 3.1])
    assert g.strict < 0.5
    # the closest view 2 m or more away faces the opposite wall from the mirror side of the room
    x, _ = views.xy[g.best_index[0]]
    assert x == pytest.approx(4.7) and g.far_best_dheading == pytest.approx(180.0)
    assert g.far_best_same_room and g.far_best_geodesic >= CFG.far
    assert g.far_best < 0.25 * g.typical  # the far wall looks more alike than a typical reference
    assert g.far_typical > 0 and g.far_typical_same_room == g.far_typical
    assert 0 < g.match_precision < 1


def test_a_box_in_front_of_the_goal_wall_breaks_the_symmetry():
    _, empty = _measure()
    _, boxed = _measure(boxes=((0.5, 2.7, 0.9, 3.5, 0.8),))
    assert boxed.far_best > 3 * empty.far_best


def test_ambiguity_and_precision_follow_their_counts():
    g = GoalLookalikes("e", 4, 1.0, 5.0, 1.0, 3.0, 180.0, True, 0, 6, 6, 2, (0, 0), (1, 0))
    assert not g.ambiguous and g.match_precision == pytest.approx(2 / 8)
    g = GoalLookalikes("e", 0, math.nan, math.nan, math.inf, math.nan, math.nan, False, 1, 0, 0, 0,
                       (-1, -1), (-1, -1))  # fmt: skip
    assert g.ambiguous and math.isnan(g.match_precision)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"spacing": 0.01}, "spacing=0.01 m; give 0.05 to 2.0"),
        ({"side": 5}, "side=5 must divide image_size=128"),
        ({"far": 0.0}, "far=0.0 m; give a distance > 0"),
    ],
)
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(IgnavError, match=message):
        LookalikeConfig(**kwargs)
