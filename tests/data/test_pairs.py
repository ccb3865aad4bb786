"""Pair sampler: targets agree with the simulator, batches are pure functions of the step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.data.pairs import CATEGORIES, ROLES, PairConfig, PairSampler, build_bank
from ignav.errors import IgnavError
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene
from ignav.sim.visibility import in_view

CFG = PairConfig(image_size=32, places=4)


@pytest.fixture(scope="module")
def bank():
    return build_bank(3, CFG, rng_seed=0)


def test_views_are_renders_of_their_poses(bank):
    renderer = Renderer(make_scene(3), 32, 32)
    for v in (0, 7, len(bank.poses) - 1):
        assert np.array_equal(bank.images[v], renderer.render(*bank.poses[v]))


def test_targets_match_the_simulator(bank):
    scene = make_scene(3)
    nav = NavGrid(scene)
    t = bank.targets
    for v in range(len(bank.poses)):
        x, y, h = bank.poses[v]
        for k, gi in enumerate(bank.goals):
            gx, gy, gh = bank.poses[gi]
            geo = nav.geodesic_distance((x, y), (gx, gy))
            assert t["geodesic"][v, k] == pytest.approx(geo, abs=1e-4)
            assert t["geodesic"][v, k] >= math.hypot(gx - x, gy - y) - 0.05
            assert t["stop"][v, k] == (geo <= 1.0)
            assert t["visible"][v, k] == in_view(scene, x, y, h, gx, gy)
            # The goal's position in the observation's frame rotates back to the world offset.
            dx, dy = t["dx"][v, k], t["dy"][v, k]
            wx, wy = math.cos(h) * dx - math.sin(h) * dy, math.sin(h) * dx + math.cos(h) * dy
            assert (wx, wy) == pytest.approx((gx - x, gy - y), abs=1e-4)
            if math.hypot(dx, dy) > 1e-3:
                assert math.atan2(dy, dx) == pytest.approx(t["bearing"][v, k], abs=1e-4)
            d = t["dheading"][v, k] - (gh - h)
            assert math.sin(d) == pytest.approx(0.0, abs=1e-5) and math.cos(d) > 0


def test_twins_are_the_same_place(bank):
    twins = np.flatnonzero(bank.roles == ROLES.index("twin"))
    for tw in twins:
        k = int(bank.place[tw])
        g = bank.poses[bank.goals[k]]
        assert math.hypot(*(bank.poses[tw][:2] - g[:2])) < 0.5 + 1e-9
        assert abs(math.remainder(bank.poses[tw][2] - g[2], math.tau)) <= math.radians(30) + 1e-9
        assert bank.category[tw, k] == CATEGORIES.index("near") and bank.targets["stop"][tw, k]
    assert (bank.category[bank.goals, np.arange(len(bank.goals))] == -1).all()


def test_batches_cover_the_categories_and_are_pure_functions_of_the_step():
    sampler = PairSampler(CFG, (0, 1000), slots=2, refresh_every=4, batch_size=96, seed=1)
    batches = [sampler.batch(s) for s in range(6)]
    fresh = PairSampler(CFG, (0, 1000), slots=2, refresh_every=4, batch_size=96, seed=1)
    again = fresh.batch(5)  # a resumed run: no history before step 5
    assert np.array_equal(again.images, batches[5].images)
    assert all(np.array_equal(again.targets[k], batches[5].targets[k]) for k in again.targets)
    assert all(0 <= s < 1000 for s in sampler.scene_seeds)
    assert len(set(sampler.scene_seeds)) >= 3  # banks were replaced along the way
    assert sampler.scenes_until(6) == sorted(set(sampler.scene_seeds))
    assert fresh.scenes_until(6) == sampler.scenes_until(6)  # whatever this process built
    counts = np.bincount(np.concatenate([b.category for b in batches]), minlength=3)
    assert (counts > 0.2 * counts.sum()).all(), counts
    b = batches[0]
    assert b.images.shape[1:] == (32, 32, 3) and b.obs.max() < len(b.images)
    assert len(b.twin) == len(b.twin_goal) == 8


def test_empty_seed_range_is_refused():
    with pytest.raises(IgnavError, match="empty"):
        PairSampler(CFG, (5, 5))


def test_visible_share_draws_that_share_from_goal_in_view_pairs(bank):
    from ignav.data.pairs import sample_pairs

    plain = sample_pairs([bank], np.random.default_rng(4), 200, 4)
    same = sample_pairs([bank], np.random.default_rng(4), 200, 4, visible_share=0.0)
    assert np.array_equal(plain.images, same.images)  # 0: exactly the category sampling
    assert bank.targets["visible"][bank.category >= 0].mean() < 0.5
    half = sample_pairs([bank], np.random.default_rng(4), 200, 4, visible_share=0.5)
    vis = half.targets["visible"]
    assert len(vis) == 200 and (vis[100:] == 1).all()  # the drawn half is all in view
    assert vis.mean() > plain.targets["visible"].mean() + 0.3
    with pytest.raises(IgnavError, match="visible_share"):
        PairSampler(CFG, (0, 10), visible_share=1.5)
