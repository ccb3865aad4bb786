"""The geometric localiser's near-wall path (`near_wall`): a goal image that faces a wall nearer
than its top edge gets a depth from the wall's plane, checked by the fog against the view."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from app_runner import run_app

from ignav.errors import IgnavError
from ignav.localize import build_localizer
from ignav.localize.geometric import (
    BANDS,
    FOG,
    NEAR_DEPTHS,
    STATS,
    describe_columns,
    fit_batch,
    fog_depth_bins,
    plane_depth,
)
from ignav.localize.pairs import PairSpec, scene_pairs
from ignav.localize.scoring import bearing_error_deg
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.scenes import CELL, custom_scene
from ignav.sim.visibility import bearing

# A 6 x 6 m room with two pictures on its east wall. The goal camera stands 0.4 m from that wall,
# turned 30 degrees to the left of facing it: in its frame the wall is the plane at distance 0.4 m
# whose normal points 30 degrees to the right (phi = -30 deg), nearer than its top edge in every
# column. The view stands back from the wall, off to the side, and sees it with its top edge.
PICTURES = [(61, 35, 0, (0.8, 0.2, 0.2)), (61, 38, 0, (0.2, 0.2, 0.8))]
WALL_D, WALL_PHI = 0.4, -math.radians(30.0)


def _room(texture: int):
    scene = custom_scene(6.0, 6.0, pictures=PICTURES)
    scene = replace(scene, wall_tex=np.full_like(scene.wall_tex, texture))
    x_wall = CELL * (scene.kind.shape[1] - 1)  # the east wall's inner face
    goal = (x_wall - WALL_D, 3.4, -WALL_PHI)
    view = (x_wall - 3.2, 2.4, 0.0)
    return Renderer(scene), goal, view


def test_a_planes_depth_is_the_renderers_depth_of_a_wall_at_a_known_distance_and_angle():
    renderer, goal, _ = _room(3)
    rgb, depth = renderer.render_rgbd(*goal)
    want = plane_depth(WALL_D, WALL_PHI, 64.0, 128)
    # the hand-made case: the ray of column c leaves at atan((63.5 - c) / 64) to the left, and
    # meets the wall where its perpendicular depth z has z (cos phi + sin phi (63.5 - c) / 64) = d
    c = 100
    assert want[c] == pytest.approx(WALL_D / (math.cos(WALL_PHI) - math.sin(WALL_PHI) * 36.5 / 64))
    np.testing.assert_allclose(want, depth[64], rtol=1e-5)  # every column, the renderer's z-buffer
    assert want.max() < 1.27  # nearer than its top edge everywhere: no column gets a depth
    assert not np.isfinite(build_localizer("geometric").analyse(rgb)[0]).any()
    # a ray that runs parallel to, or away from, the plane never meets it
    z = plane_depth(0.5, math.radians(80.0), 64.0, 128)  # a wall along the left
    assert np.isfinite(z[0]) and np.isnan(z[-1])


def test_the_fog_finds_the_near_walls_plane_against_a_view_that_sees_its_top_edge():
    renderer, goal, view = _room(3)
    (g, true_depth), v = renderer.render_rgbd(*goal), renderer.render(*view)
    loc = build_localizer("geometric")
    ga, va = loc.analyse(g), loc.analyse(v)
    assert np.isfinite(va[0]).sum() > 100  # the view has the wall's top edge
    z0, width, n = NEAR_DEPTHS
    bins = fog_depth_bins(g, ga[0], v, va[0], FOG, 80.0, z0, width, n)
    k = np.floor((true_depth[64] - z0) / width).astype(int)
    assert bins[np.arange(128), k].mean() > 0.95  # the fog allows each column's true depth
    assert bins.sum(1).max() < n // 2  # and rules most depths out
    gs, vs, planes = loc.near_wall_pair(ga, va)
    assert planes[0, 0] == pytest.approx(WALL_D, abs=0.05)
    assert math.degrees(planes[0, 1]) == pytest.approx(math.degrees(WALL_PHI), abs=3.0)
    assert np.isnan(planes[1:]).all()  # one wall: no second plane
    rel = np.abs(gs[0] - true_depth[64]) / true_depth[64]
    assert np.isfinite(gs[0]).all() and np.median(rel) < 0.1
    # both sides described in the near-wall bands (6 numbers a column), the view's depth its own
    assert gs[3].shape == vs[3].shape == (128, 6)
    np.testing.assert_array_equal(vs[0], va[0])


@pytest.mark.parametrize("texture", [0, 1, 3, 5])  # plain, stripes, bricks, bands
def test_a_goal_facing_a_near_wall_gets_a_fix_within_10_degrees(texture):
    renderer, goal, view = _room(texture)
    g, v = renderer.render(*goal)[None], renderer.render(*view)[None]
    truth = {"bearing": np.array([bearing(*view, *goal[:2])])}
    assert abs(math.degrees(truth["bearing"][0])) > 15  # straight ahead would be wrong
    loc = build_localizer("geometric")
    stats = loc.statistics(g, v)
    est = loc.scores(stats)
    assert bearing_error_deg(est, truth)[0] < 10.0
    assert est.range[0] == pytest.approx(math.dist(view[:2], goal[:2]), rel=0.25)
    assert stats[0, STATS.index("goal_columns")] == 0  # the image's own count
    # the confidence of a near-wall fit is scaled by near_wall_confidence
    full = build_localizer("geometric", near_wall_confidence=1.0).scores(stats).confidence[0]
    assert full > 0 and est.confidence[0] == pytest.approx(loc.config.near_wall_confidence * full)
    # without the switch the goal image gives no fix
    off = build_localizer("geometric", near_wall=False).estimate(g, v)
    assert np.isnan(off.range[0]) and off.bearing[0] == 0.0


@pytest.mark.parametrize("texture", [0, 3])
@pytest.mark.parametrize("view_at", [(3.0, 2.5, 15.0), (2.5, 3.0, 75.0)])
def test_a_goal_facing_a_near_corner_gets_a_fix_within_10_degrees(texture, view_at):
    """A goal camera 0.5 m from the east wall and 0.4 m from the north wall, turned 30 degrees:
    the image is one corner of two near walls. The fog's tolerance at that range lets one plane
    through the corner pass for both (a coarse depth), and the fit is still right."""
    scene = custom_scene(
        6.0, 6.0, pictures=[(61, 55, 0, (0.8, 0.2, 0.2)), (58, 61, 2, (0.2, 0.2, 0.8))]
    )
    scene = replace(scene, wall_tex=np.full_like(scene.wall_tex, texture))
    renderer = Renderer(scene)
    east, north = CELL * (scene.kind.shape[1] - 1), CELL * (scene.kind.shape[0] - 1)
    goal = (east - 0.5, north - 0.4, math.radians(30.0))
    view = (east - view_at[0], north - view_at[1], math.radians(view_at[2]))
    (g, true_depth), v = renderer.render_rgbd(*goal), renderer.render(*view)
    truth = {"bearing": np.array([bearing(*view, *goal[:2])])}
    assert abs(math.degrees(truth["bearing"][0])) > 15
    loc = build_localizer("geometric")
    ga = loc.analyse(g)
    assert not np.isfinite(ga[0]).any()
    gs, _, _ = loc.near_wall_pair(ga, loc.analyse(v))
    assert np.isfinite(gs[0]).all()
    assert np.median(np.abs(gs[0] - true_depth[64]) / true_depth[64]) < 0.2
    est = loc.estimate(g[None], v[None])
    assert bearing_error_deg(est, truth)[0] < 10.0
    assert est.range[0] == pytest.approx(math.dist(view[:2], goal[:2]), rel=0.25)


def test_where_no_plane_agrees_with_the_view_the_pair_keeps_the_edge_depths_fit():
    renderer, (gx, gy, gh), _ = _room(3)
    goal = renderer.render(gx - 0.2, gy, gh)[None]  # 0.6 m away: a few columns see a top edge
    view = renderer.render(gx, gy - 1.0, 0.0)[None]  # 0.4 m from the wall, facing it: no depth
    on, off = build_localizer("geometric"), build_localizer("geometric", near_wall=False)
    ga, va = on.analyse(goal[0]), on.analyse(view[0])
    assert off.config.min_inliers <= np.isfinite(ga[0]).sum() < on.config.near_wall_columns
    assert not np.isfinite(va[0]).any()
    assert np.isnan(on.near_wall_pair(ga, va)[2]).all()
    np.testing.assert_array_equal(on.statistics(goal, view), off.statistics(goal, view))


def test_with_the_switch_off_the_fit_is_the_edge_depth_one_and_on_it_changes_only_near_walls():
    _, nav = load_scene("gridhouse/100000")
    rng = np.random.default_rng(5)
    cells = nav.standable_points()
    goals = [(*cells[rng.integers(len(cells))], rng.uniform(-math.pi, math.pi)) for _ in range(24)]
    pairs = scene_pairs(100000, goals, PairSpec(views_per_goal=2), 0)
    on, off = build_localizer("geometric"), build_localizer("geometric", near_wall=False)
    s_on = on.statistics(pairs.goal_rgb, pairs.rgb)
    s_off = off.statistics(pairs.goal_rgb, pairs.rgb)
    goals_an = [off.analyse(g) for g in pairs.goal_rgb]
    views_an = [off.analyse(v) for v in pairs.rgb]
    np.testing.assert_array_equal(s_off, fit_batch(goals_an, views_an, off.camera, off.config))
    own = s_off[:, STATS.index("goal_columns")]
    near = own < on.config.near_wall_columns
    assert 4 <= near.sum() < len(pairs) - 10
    np.testing.assert_array_equal(s_on[~near], s_off[~near])  # bitwise, where the edge gives depth
    np.testing.assert_array_equal(s_on[:, STATS.index("goal_columns")], own)
    none = own < off.config.min_inliers  # no depth at all: no fix without the switch
    assert none.any() and (none <= near).all()
    assert (s_off[none, 0] == 0).all() and np.isnan(s_off[none, STATS.index("range")]).all()
    assert (s_on[none, 0] > 0).any()
    # an analysis is its edge depth described: the split of `analyse_image` changes nothing
    cam, cfg = off.camera, off.config
    for img, an in zip(pairs.goal_rgb[:6], goals_an[:6], strict=True):
        again = describe_columns(
            img, an[0], cam.focal, cam.camera_height, cam.wall_height, FOG, np.asarray(BANDS),
            cfg.verify_max, cfg.rare_max, cfg.tangent_window,
        )  # fmt: skip
        for a, b in zip(an, again, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("key", "bad", "line"),
    [
        ("near_wall", "yes", "localizer.near_wall must be true or false, got 'yes'"),
        ("near_wall_planes", 0, r"near_wall_planes must be an integer in \[1, 4\], got 0"),
        ("near_wall_planes", 1.5, r"near_wall_planes must be an integer in \[1, 4\], got 1\.5"),
        ("near_wall_columns", 0, r"localizer.near_wall_columns must be an integer >= 1, got 0"),
        ("near_wall_confidence", -0.1, r"near_wall_confidence must be a number in \[0, 1\], got -"),
        ("near_wall_confidence", True, r"near_wall_confidence must be a number in \[0, 1\], got T"),
    ],
)
def test_bad_near_wall_settings_are_refused(key, bad, line):
    with pytest.raises(IgnavError, match=line):
        build_localizer("geometric", **{key: bad})


def test_the_benchmark_refuses_a_bad_near_wall_setting_in_one_line_and_writes_nothing(tmp_path):
    proc = run_app(
        "ignav.analysis.localize", "data=smoke", "views_per_goal=1", "choose_views_per_goal=1",
        "progress=false", "+localizer.near_wall_planes=9", cwd=tmp_path,
        env={"IGNAV_ROOT": str(tmp_path)},
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == ["error: localizer.near_wall_planes must be an integer in [1, 4], got 9"]
    runs = tmp_path / "outputs" / "localize" / "runs"
    assert not runs.exists() or not any(runs.iterdir())
