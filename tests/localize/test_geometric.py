"""The geometric goal localiser: depth from images, estimates on real pairs, determinism, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.localize import Camera, GeometricConfig, build_localizer, localizer_from_config
from ignav.localize.geometric import (
    IN_VIEW_FEATURES,
    RARE_CONFIDENCE,
    RARE_SCORE,
    STATS,
    _desc_dist,
    _desc_dists,
    fit_in_view_weights,
    fit_proposals,
    in_view_features,
    rare_codes,
    rare_columns,
)
from ignav.localize.pairs import PairSpec, scene_pairs
from ignav.localize.scoring import auc, bearing_error_deg, right
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.visibility import bearing

SCENE = 100000  # a val-split scene


def _views(n: int, seed: int):
    scene, nav = load_scene(f"gridhouse/{SCENE}")
    renderer = Renderer(scene)
    rng = np.random.default_rng(seed)
    cells = nav.standable_points()
    for _ in range(n):
        x, y = cells[rng.integers(len(cells))]
        h = rng.uniform(-math.pi, math.pi)
        yield renderer.render_rgbd(x, y, h)


def test_column_depth_follows_the_renderer_from_the_wall_top_and_the_texture():
    loc = build_localizer("geometric", texture_depth=True)
    far, near = [], []
    for rgb, depth in _views(40, 0):
        est = loc.analyse(rgb)[0]
        true = depth[63].astype(np.float64)  # the row above the horizon always shows wall
        ok = np.isfinite(est)
        rel = np.abs(est[ok] - true[ok]) / true[ok]
        far += list(rel[true[ok] >= 1.3])
        near += list(rel[true[ok] < 1.3])
        assert ok[true >= 1.35].all()  # every wall whose top edge is in view gets a depth
    far, near = np.array(far), np.array(near)
    assert np.median(far) < 0.02 and np.quantile(far, 0.9) < 0.05
    assert len(near) > 100 and np.median(near) < 0.03  # near walls: from the texture's heights


def _wall_direction_errors(window: int) -> np.ndarray:
    """Degrees between each column's wall direction and the nearest world axis, turned into the
    camera's frame (GridHouse's walls are all axis-aligned), on views at random headings."""
    loc = build_localizer("geometric", tangent_window=window)
    scene, nav = load_scene(f"gridhouse/{SCENE}")
    renderer = Renderer(scene)
    rng = np.random.default_rng(1)
    cells = nav.standable_points()
    errs = []
    for _ in range(30):
        x, y = cells[rng.integers(len(cells))]
        h = rng.uniform(-math.pi, math.pi)
        tang = loc.analyse(renderer.render(x, y, h))[2]
        ok = np.isfinite(tang[:, 0])
        d = np.arctan2(tang[ok, 1], tang[ok, 0]) + h  # an axis direction: a multiple of 90 deg
        errs += list(np.degrees(np.abs((d + math.pi / 4) % (math.pi / 2) - math.pi / 4)))
    return np.array(errs)


def test_wall_directions_from_a_fitted_line_beat_the_two_column_rule():
    fitted, local = _wall_direction_errors(8), _wall_direction_errors(0)
    assert len(fitted) > len(local) > 500  # more columns get a direction
    assert np.median(fitted) < 2.0 and np.quantile(fitted, 0.75) < 6.0
    for q in (0.5, 0.75):  # the two-column rule takes the staircase's flat steps for the wall
        assert np.quantile(fitted, q) < 0.5 * np.quantile(local, q)


def test_a_view_stepped_back_from_the_goal_finds_it_straight_ahead():
    loc = build_localizer("geometric")
    scene, nav = load_scene(f"gridhouse/{SCENE}")
    renderer = Renderer(scene)
    rng = np.random.default_rng(3)
    cells = nav.standable_points()
    done = 0
    for _ in range(3000):
        gx, gy = cells[rng.integers(len(cells))]
        gh = rng.uniform(-math.pi, math.pi)
        x, y = gx - 1.5 * math.cos(gh), gy - 1.5 * math.sin(gh)
        goal_rgb, goal_depth = renderer.render_rgbd(gx, gy, gh)
        if not nav.is_free(x, y) or goal_depth[63, 64] < 1.5:
            continue
        rgb, depth = renderer.render_rgbd(x, y, gh)
        if depth[63, 64] < goal_depth[63, 64] + 1.4:  # a wall between the two cameras
            continue
        est = loc.estimate(goal_rgb[None], rgb[None])
        assert np.isfinite(est.range[0])  # a fix (its confidence may be low: plain walls)
        assert abs(math.degrees(est.bearing[0])) < 10.0
        assert est.range[0] == pytest.approx(1.5, rel=0.1)
        # in view: well above the threshold the app chooses on val (0.25); one of these goal
        # images has a furniture top that passes for floor, which costs its score some
        assert est.in_view[0] > 0.4
        done += 1
        if done == 3:
            return
    pytest.fail("no clear pose found")


@pytest.fixture(scope="module")
def pairs():
    _, nav = load_scene(f"gridhouse/{SCENE}")
    rng = np.random.default_rng(1)
    cells = nav.standable_points()
    goals = [(*cells[rng.integers(len(cells))], rng.uniform(-math.pi, math.pi)) for _ in range(40)]
    return scene_pairs(SCENE, goals, PairSpec(views_per_goal=2), 0)


def test_on_pairs_sharing_the_goal_view_it_beats_straight_ahead(pairs):
    est = build_localizer("geometric").estimate(pairs.goal_rgb, pairs.rgb)
    shared = pairs.truth["overlap"] >= 0.5
    assert shared.sum() >= 15
    err = bearing_error_deg(est, pairs.truth)[shared]
    prior = np.degrees(np.abs(pairs.truth["bearing"][shared]))
    assert np.median(err) < 10.0 and np.median(err) < 0.6 * np.median(prior)
    # the in-view score ranks pairs by shared content better than chance
    assert auc(est.in_view, pairs.truth["overlap"] >= 0.25) > 0.65


def test_the_fit_gives_the_goal_cameras_heading_relative_to_the_view(pairs):
    est = build_localizer("geometric").estimate(pairs.goal_rgb, pairs.rgb)
    rel = np.array([g[2] - p[2] for g, p in zip(pairs.goal_pose, pairs.pose, strict=True)])
    err = np.degrees(np.abs(np.angle(np.exp(1j * (est.heading - rel)))))
    right = bearing_error_deg(est, pairs.truth) < 10.0  # fixes whose position is right
    assert right.sum() >= 10
    assert np.median(err[right]) < 5.0  # the rotation of a right fix is right too
    assert (est.heading[~np.isfinite(est.range)] == 0).all()


def test_pairs_carry_the_simulators_truth(pairs):
    for i in range(0, len(pairs), 7):
        (gx, gy, _), (x, y, h) = pairs.goal_pose[i], pairs.pose[i]
        assert pairs.truth["bearing"][i] == pytest.approx(bearing(x, y, h, gx, gy))
        assert pairs.truth["range"][i] == pytest.approx(math.hypot(gx - x, gy - y))
        assert 0.3 - 1e-9 <= pairs.truth["range"][i] <= 5.0 + 1e-9
    assert 0.3 < pairs.truth["in_frustum"].mean() < 0.7


def test_the_fits_distance_table_holds_each_columns_descriptor_distance():
    """`fit_pair` looks descriptor distances up in one table per pair; the table must hold
    exactly what `_desc_dist` gives (NaN descriptors: 1e9), so that the answers stay the same."""
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0, 1, (40, 12)), rng.uniform(0, 1, (37, 12))
    a[[3, 9], 5] = np.nan
    b[[0, 20], 11] = np.nan
    table = _desc_dists(a, b)
    want = np.array([[_desc_dist(a, i, b, j) for j in range(37)] for i in range(40)])
    np.testing.assert_array_equal(table, want)
    assert (table[[3, 9]] == 1e9).all() and (table[:, [0, 20]] == 1e9).all()


def test_a_wall_face_in_the_renderers_lesser_shade_is_rare_by_colour_but_not_shade_free():
    """The renderer draws x-facing walls 1.0 bright and y-facing ones 0.8: by colour, the few
    columns of a room's other face look rare; shade-free (over each column's mean) they are the
    same wall, and only a picture's columns stay rare."""
    wall = np.array([0.6, 0.5, 0.4, 0.3, 0.6, 0.5, 0.4, 0.3, 0.6, 0.5, 0.4, 0.3])  # 4 bands x rgb
    picture = np.array([0.1, 0.8, 0.2] * 4)
    desc = np.stack([wall] * 100 + [0.8 * wall] * 10 + [picture] * 6)
    depth = np.full(len(desc), 2.0)
    depth[-1] = np.nan  # a column without a depth is never rare
    rare = np.zeros(len(desc), bool)
    rare[100:115] = True
    np.testing.assert_array_equal(rare_columns(depth, desc, 0.04, 0.2), rare)
    rare[100:110] = False
    np.testing.assert_array_equal(rare_columns(depth, desc, 0.04, 0.2, True), rare)
    # the codes: each bit from its own rarity; without shade-free bits both are the colour's
    both = RARE_CONFIDENCE + RARE_SCORE
    colour = rare_columns(depth, desc, 0.04, 0.2)
    np.testing.assert_array_equal(rare_codes(depth, desc, 0.04, 0.2), both * colour)
    codes = rare_codes(depth, desc, 0.04, 0.2, RARE_SCORE)
    np.testing.assert_array_equal(codes[100:110], RARE_CONFIDENCE)  # rare for the confidence only
    np.testing.assert_array_equal(codes[110:115], both)
    assert not codes[:100].any() and codes[115] == 0


def test_the_shade_free_score_changes_the_choice_not_the_confidences_count(pairs):
    """`shade_free_score` (opt-in) scores motions with the shade-free rare columns; the
    statistic the confidence reads (`rare_inliers`) still counts the colour's."""
    off = build_localizer("geometric")
    on = build_localizer("geometric", shade_free_score=True)
    assert not (off.config.shade_free_score or off.config.shade_free_confidence)
    a, b = off.statistics(pairs.goal_rgb, pairs.rgb), on.statistics(pairs.goal_rgb, pairs.rgb)
    assert not np.array_equal(a, b)
    # where both fits chose the same motion with the same agreements, the count is the same
    same = (a[:, 0] == b[:, 0]) & (a[:, STATS.index("bearing")] == b[:, STATS.index("bearing")])
    rare = STATS.index("rare_inliers")
    assert same.sum() > len(a) // 2 and (a[same, rare] == b[same, rare]).all()
    both = build_localizer(
        "geometric", shade_free_score=True, shade_free_confidence=True
    ).statistics(pairs.goal_rgb[same], pairs.rgb[same])
    assert (both[:, rare] <= b[same, rare]).all() and (both[:, rare] < b[same, rare]).any()
    with pytest.raises(IgnavError, match=r"localizer\.shade_free_score must be true or false"):
        build_localizer("geometric", shade_free_score=1)


def test_the_preview_verifies_in_full_exactly_the_best_of_it(pairs):
    """With a preview, `keep` proposals (the best of the preview) and up to `keep` more (the best
    of it elsewhere) are verified in full, with the rows a full verification gives them; the
    others can never be chosen. A `keep` as large as every proposal gives the same answers as no
    preview, and a preview changes no proposal."""
    full = build_localizer("geometric")
    prev = build_localizer("geometric", preview_step=4, preview_keep=5)
    cut = 0
    for b in range(0, 80, 4):
        g, v = full.analyse(pairs.goal_rgb[b]), full.analyse(pairs.rgb[b])
        hyps, rows = fit_proposals(g, v, full.camera, full.config)
        hyps_p, rows_p = fit_proposals(g, v, prev.camera, prev.config)
        np.testing.assert_array_equal(hyps, hyps_p)
        kept = np.isfinite(rows_p[:, STATS.index("score")])
        assert min(len(hyps), 5) <= kept.sum() <= min(len(hyps), 10)
        np.testing.assert_array_equal(rows_p[kept], rows[kept])
        assert (rows_p[~kept, STATS.index("score")] == -np.inf).all()
        cut += len(hyps) > 5
    assert cut >= 10  # most pairs have more proposals than the preview keeps
    everything = build_localizer("geometric", preview_step=4, preview_keep=10**6)
    np.testing.assert_array_equal(
        everything.statistics(pairs.goal_rgb[:20], pairs.rgb[:20]),
        full.statistics(pairs.goal_rgb[:20], pairs.rgb[:20]),
    )


def test_estimates_are_deterministic_and_batch_independent(pairs):
    loc = build_localizer("geometric")
    a = loc.estimate(pairs.goal_rgb[:12], pairs.rgb[:12])
    b = loc.estimate(pairs.goal_rgb[:12], pairs.rgb[:12])
    one = [loc.estimate(pairs.goal_rgb[i : i + 1], pairs.rgb[i : i + 1]) for i in range(12)]
    for key in ("in_view", "bearing", "range", "confidence", "heading"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        np.testing.assert_array_equal(
            getattr(a, key), np.concatenate([getattr(o, key) for o in one])
        )
    fix = np.isfinite(a.range)
    assert (a.bearing[~fix] == 0).all() and (a.confidence[~fix] == 0).all()


def test_bad_input_is_one_clear_error(pairs):
    loc = build_localizer("geometric")
    g, v = pairs.goal_rgb[:2], pairs.rgb[:2]
    with pytest.raises(IgnavError, match="images are 64x64, but the localiser's camera is 128x128"):
        loc.estimate(g[:, ::2, ::2], v[:, ::2, ::2])
    with pytest.raises(IgnavError, match="empty batch"):
        loc.estimate(g[:0], v[:0])
    with pytest.raises(IgnavError, match="must be uint8"):
        loc.estimate(g.astype(np.float32), v)
    with pytest.raises(IgnavError, match="one image"):
        loc.estimate(g[0], v[0])
    with pytest.raises(IgnavError, match="holds 2 images but rgb holds 1"):
        loc.estimate(g, v[:1])
    with pytest.raises(IgnavError, match="did you mean 'verify_max'"):
        build_localizer("geometric", verify_mx=0.1)
    with pytest.raises(IgnavError, match=r"unknown localizer 'geometrc'.*did you mean 'geometric'"):
        build_localizer("geometrc")
    with pytest.raises(IgnavError, match=r"localizer\.depth_tol must be a number in"):
        build_localizer("geometric", depth_tol=-1)
    # the confidence's and the score's settings: a zero would divide, a negative would invert
    for key, bad, line in [
        ("support_full", 0, r"support_full must be an integer >= 1, got 0"),
        ("features_full", 2.5, r"features_full must be an integer >= 1, got 2\.5"),
        ("rare_max", -0.1, r"rare_max must be a number in \[0, 1\], got -0\.1"),
        ("refine_slack", 2, r"refine_slack must be a number in \[0, 1\], got 2"),
        ("floor_weight", "x", r"floor_weight must be a number >= 0, got 'x'"),
        ("rare_weight", -1, r"rare_weight must be a number >= 0, got -1"),
        ("tangent_window", 1.5, r"tangent_window must be an integer in \[0, 32\], got 1\.5"),
        ("in_view_weights", (1.0, 2.0), r"in_view_weights must be empty or 9 numbers"),
        ("in_view_weights", "abc", r"in_view_weights must be empty or 9 numbers"),
        ("score_full", -1, r"score_full must be a number >= 0, got -1"),
        ("explained_power", "x", r"explained_power must be a number >= 0, got 'x'"),
        ("in_view_power", -0.5, r"in_view_power must be a number >= 0, got -0\.5"),
        ("preview_step", 0, r"preview_step must be an integer in \[1, 16\], got 0"),
        ("preview_keep", 0, r"preview_keep must be an integer >= 1, got 0"),
    ]:
        with pytest.raises(IgnavError, match=line):
            build_localizer("geometric", **{key: bad})


@pytest.mark.slow
def test_the_shipped_in_view_weights_are_their_refit_on_the_train_scene_pairs():  # both localisers
    from ignav.analysis.localize_weights import WEIGHT_PAIRS, refit_in_view_weights

    assert WEIGHT_PAIRS["split"] == "train"  # free labels; never the pairs that choose or report

    shipped = GeometricConfig().in_view_weights
    assert len(shipped) == len(IN_VIEW_FEATURES) + 1
    np.testing.assert_allclose(refit_in_view_weights(), shipped, atol=1e-4)
    # the learned localiser's, fitted on its own statistics of the same pairs
    from ignav.localize.learned import LearnedConfig

    learned = refit_in_view_weights(["localizer=learned"])
    np.testing.assert_allclose(learned, LearnedConfig().in_view_weights, atol=1e-4)


def test_the_refit_command_refuses_a_bad_override_in_one_line(capsys):
    from ignav.analysis.localize_weights import main

    with pytest.raises(SystemExit) as exit_info:
        main(["choose_on=nowhere"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: choose_on must be one of")
    main(["--help"])
    assert "refit the geometric localiser's in-view weights" in capsys.readouterr().out


def test_fit_proposals_is_the_search_the_fit_picks_its_best_motion_from(pairs):
    loc = build_localizer("geometric", refine_iters=0)  # the best proposal, unrefined
    stats = loc.statistics(pairs.goal_rgb, pairs.rgb)
    score, goal_columns = STATS.index("score"), STATS.index("goal_columns")
    checked = near = 0
    for b in range(len(pairs)):
        g, v = loc.analyse(pairs.goal_rgb[b]), loc.analyse(pairs.rgb[b])
        own = np.isfinite(g[0]).sum()
        if own < loc.config.near_wall_columns:  # a near wall: the search runs on its planes' depth
            gs, vs, planes = loc.near_wall_pair(g, v)
            if not np.isnan(planes[0, 0]):  # else the edge depth's own search
                g, v = gs, vs
                near += 1
        hyps, st = fit_proposals(g, v, loc.camera, loc.config)
        assert hyps.shape == (len(st), 3) and st.shape[1] == len(STATS)
        assert stats[b, goal_columns] == own  # the image's own count, near wall or not
        if len(st) == 0:
            assert stats[b, 0] == 0  # no proposal, no fix
            continue
        best = st[np.argmax(st[:, score])]
        keep = [i for i, n in enumerate(STATS) if n not in ("second_score", "goal_columns")]
        np.testing.assert_array_equal(best[keep], stats[b, keep])
        checked += 1
    assert checked >= len(pairs) // 2 and near >= 2


def test_the_in_view_features_of_a_hand_made_fit():
    row = np.zeros((1, len(STATS)))
    for name, value in [("inliers", 32), ("contradictions", 8), ("score", 100.0), ("floor", 10.0),
                        ("goal_columns", 64), ("second_score", 25.0), ("bearing", -0.5)]:  # fmt: skip
        row[0, STATS.index(name)] = value
    got = dict(zip(IN_VIEW_FEATURES, in_view_features(row, 128, floor_weight=2.0)[0], strict=True))
    want = {"inliers": 0.25, "contradictions": 0.0625, "wall_score": 80 / 128,
            "floor_agreement": 10 / 128, "goal_columns": 0.5, "ambiguity": 0.25,
            "log_inliers": np.log(33.0), "abs_bearing": 0.5}  # fmt: skip
    assert got == pytest.approx(want)


def test_the_in_view_score_is_the_logistic_model_of_its_features(pairs):
    loc = build_localizer("geometric")
    stats = loc.statistics(pairs.goal_rgb, pairs.rgb)
    w = np.asarray(loc.config.in_view_weights)
    z = w[0] + in_view_features(stats, 128, loc.config.floor_weight) @ w[1:]
    np.testing.assert_allclose(loc.scores(stats).in_view, 1.0 / (1.0 + np.exp(-z)))
    # no weights: the verified share of the goal's columns
    plain = build_localizer("geometric", in_view_weights=())
    np.testing.assert_array_equal(plain.scores(stats).in_view, stats[:, 0] / 128)
    # a refit on these pairs ranks them at least as well as the share
    seen = pairs.truth["overlap"] >= 0.25
    weights = fit_in_view_weights(stats, seen, 128, loc.config.floor_weight)
    refit = build_localizer("geometric", in_view_weights=weights)
    assert auc(refit.scores(stats).in_view, seen) >= auc(stats[:, 0], seen)


THIRD_ROUND = {"score_full": 256.0, "explained_power": 3.0, "in_view_power": 1.0}  # opt-in


def test_the_confidence_is_the_documented_product_and_ranks_better_than_the_old_one(pairs):
    # the default is the second round's confidence times the in-view score squared (fifth round;
    # the tracker did not gain from the third round's)
    default = build_localizer("geometric").config
    assert (default.score_full, default.explained_power, default.in_view_power) == (0, 0, 2)
    loc = build_localizer("geometric", **THIRD_ROUND)
    cfg = loc.config
    stats = loc.statistics(pairs.goal_rgb, pairs.rgb)
    est = loc.scores(stats)
    col = {name: stats[:, i] for i, name in enumerate(STATS)}
    n_in = col["inliers"]
    want = (
        np.minimum(col["rare_inliers"] / cfg.features_full, 1.0)
        * np.clip(col["score"] / cfg.score_full, 0.0, 1.0)
        * np.clip(1.0 - col["second_score"] / np.maximum(col["score"], 1.0), 0.0, 1.0)
        * n_in
        / np.maximum(n_in + col["contradictions"], 1.0)
        * (n_in / np.maximum(col["in_view_columns"], 1.0)) ** cfg.explained_power
        * est.in_view**cfg.in_view_power
    )
    fix = n_in >= cfg.min_inliers
    # a near-wall fit (the goal image's own columns with a depth too few) is scaled down
    near = np.where(col["goal_columns"] < cfg.near_wall_columns, cfg.near_wall_confidence, 1.0)
    assert cfg.near_wall_confidence < 1.0 and (fix & (near < 1) & (want > 0)).any()
    want = want * near
    np.testing.assert_allclose(est.confidence, np.where(fix, np.clip(want, 0, 1), 0.0))
    # the second round's confidence, with the three settings off
    old = build_localizer("geometric", in_view_power=0.0)
    conf_old = old.scores(stats).confidence
    want_old = (
        np.minimum(col["rare_inliers"] / cfg.features_full, 1.0)
        * np.minimum(n_in / cfg.support_full, 1.0)
        * np.clip(1.0 - col["second_score"] / np.maximum(col["score"], 1.0), 0.0, 1.0)
        * n_in
        / np.maximum(n_in + col["contradictions"], 1.0)
    )
    np.testing.assert_allclose(conf_old, np.where(fix, np.clip(want_old * near, 0, 1), 0.0))
    # the default: that times the in-view score squared
    now = build_localizer("geometric").scores(stats)
    np.testing.assert_allclose(
        now.confidence, np.where(fix, np.clip(want_old * now.in_view**2 * near, 0, 1), 0.0)
    )
    # on these val-scene pairs: right answers on shared content against pairs sharing nothing
    ok = right(est, pairs.truth) & (pairs.truth["overlap"] >= 0.25)
    judged = ok | (pairs.truth["overlap"] <= 0)
    assert auc(est.confidence[judged], ok[judged]) >= auc(conf_old[judged], ok[judged])


def test_a_localiser_whose_camera_is_not_the_sims_is_refused():
    sim = {"width": 128, "height": 128, "hfov_deg": 90.0, "camera_height": 1.25}
    cfg = {"name": "geometric", "camera": {**sim, "hfov_deg": 70.0}}
    with pytest.raises(IgnavError, match=r"hfov 70 deg.*but the sim's is 128x128, hfov 90 deg"):
        localizer_from_config(cfg, type("Sim", (), sim))
    assert Camera(**sim).focal == pytest.approx(64.0)
