"""The imperfect goal locator: each error laid on the in-view inputs as documented, reproducibly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.locator import LocatorErrors, bin_bearing
from ignav.sim.step_inputs import env_step_inputs
from ignav.sim.visibility import bearing, in_view
from ignav.task import TURN_LEFT

NAMES = ["goal_bearing_in_view", "goal_in_view", "collided"]


@pytest.fixture(scope="module")
def turning():
    """An env turning on the spot (a full turn: the goal enters and leaves the view), and each
    step's (in view, true bearing)."""
    from ignav.sim.env import GridHouseEnv
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene

    scene = make_scene(200000)
    ep = sample_episodes(scene, NavGrid(scene), {("straight", "easy"): 1}, seed=1)[0]
    env = GridHouseEnv(width=16, height=16)
    env.reset(options={"episode": ep})
    truth = []
    for _ in range(12):
        s = env.state
        seen = in_view(env.scene, s.x, s.y, s.heading, *ep.goal_position, env.hfov_deg)
        truth.append((seen, bearing(s.x, s.y, s.heading, *ep.goal_position)))
        env.step(TURN_LEFT)
    env.reset(options={"episode": ep})
    assert any(t[0] for t in truth) and not all(t[0] for t in truth)
    return env, truth


def _rows(env, locator, seed=7):
    """The locator's rows over the full turn, from the episode's start."""
    env.reset(options={"episode": env.episode})
    locator.start(0, seed)
    rows = []
    for _ in range(12):
        rows.append(locator.row(0, env))
        env.step(TURN_LEFT)
    return np.array(rows)


def test_bins_are_the_centres_of_equal_slices_of_the_view():
    h = math.radians(90)
    # 3 bins of 30 degrees: centres -30, 0, +30; outside the view goes to the outer bins.
    for deg, centre in ((10, 0), (-14, 0), (20, 30), (-44, -30), (60, 30), (-80, -30)):
        assert math.isclose(math.degrees(bin_bearing(math.radians(deg), 3, h)), centre)
    # 2 bins: left or right of the heading, at +-22.5 degrees.
    assert math.isclose(math.degrees(bin_bearing(math.radians(1), 2, h)), 22.5)
    assert math.isclose(math.degrees(bin_bearing(math.radians(-1), 2, h)), -22.5)


def test_no_errors_is_the_exact_input(turning):
    env, _ = turning
    locator = LocatorErrors(NAMES)
    assert not locator.active
    exact = _rows(env, locator)
    env.reset(options={"episode": env.episode})
    for row in exact:
        np.testing.assert_array_equal(row, env_step_inputs(NAMES, env))
        env.step(TURN_LEFT)


def test_binned_bearing_reads_the_bin_centre_only_while_in_view(turning):
    env, truth = turning
    exact = _rows(env, LocatorErrors(NAMES))
    # 4 bins (centres +-11.25 and +-33.75 degrees): this goal's bearings are multiples of 30.
    binned = _rows(env, LocatorErrors(NAMES, bearing_bins=4))
    for row, ref, (seen, b) in zip(binned, exact, truth, strict=True):
        if seen:
            got = math.atan2(row[1], row[0])
            assert math.isclose(got, bin_bearing(b, 4, math.radians(90)), abs_tol=1e-5)
            assert row[2] == row[3] == 1.0
        else:
            np.testing.assert_array_equal(row, ref)  # out of view: zeros, untouched
    assert any(not np.allclose(r, e) for r, e in zip(binned, exact, strict=True))


def test_misses_and_false_alarms_flip_what_the_locator_says(turning):
    env, truth = turning
    seen = np.array([t[0] for t in truth])
    # Every detection missed: the in-view blocks read as out of view; collided is untouched.
    missed = _rows(env, LocatorErrors(NAMES, miss=1.0))
    assert (missed[:, :4] == 0).all() and (
        missed[:, 4] == _rows(env, LocatorErrors(NAMES))[:, 4]
    ).all()
    # Every out-of-view step a false alarm: bit 1 at a bearing inside the view; in view: exact.
    alarmed = _rows(env, LocatorErrors(NAMES, false_alarm=1.0))
    exact = _rows(env, LocatorErrors(NAMES))
    assert (alarmed[:, 2] == 1).all() and (alarmed[:, 3] == 1).all()
    np.testing.assert_array_equal(alarmed[seen], exact[seen])
    fake = np.arctan2(alarmed[~seen, 1], alarmed[~seen, 0])
    assert (np.abs(fake) <= math.radians(45) + 1e-6).all() and len(set(fake.round(6))) == len(fake)
    # A rate between 0 and 1: reproducible per episode seed, different for another seed.
    half = LocatorErrors(NAMES, miss=0.5, false_alarm=0.5)
    runs = [_rows(env, half, seed) for seed in (7, 7, 8)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_bearing_noise_draws_afresh_each_step_or_once_per_episode(turning):
    env, truth = turning
    exact = _rows(env, LocatorErrors(NAMES))
    for kind in ("step", "episode"):
        noisy = _rows(env, LocatorErrors(NAMES, bearing_noise_deg=30, bearing_noise_kind=kind))
        seen = [t[0] for t in truth]
        shift = [
            math.remainder(math.atan2(n[1], n[0]) - math.atan2(e[1], e[0]), math.tau)
            for n, e, v in zip(noisy, exact, seen, strict=True)
            if v
        ]
        assert len(shift) > 1
        assert len(set(np.round(shift, 6))) == (len(shift) if kind == "step" else 1), kind


@pytest.mark.parametrize(
    ("names", "kwargs", "message"),
    [
        (
            ["goal_pose"],
            {"miss": 0.5},
            r"eval\.in_view_miss model a goal detector.*inputs=\[goal_pose\]; leave eval\.in_view_miss=0",
        ),
        (
            ["goal_pose", "goal_in_view"],
            {"bearing_bins": 3},
            r"eval\.bearing_bins model a goal detector",
        ),
        (["goal_in_view"], {"bearing_bins": 3}, r"eval\.bearing_bins=3 bins.*carries none"),
        (
            ["goal_pose_in_view"],
            {"false_alarm": 0.1},
            r"eval\.in_view_false_alarm=0\.1 needs.*not goal_pose_in_view",
        ),
        (["goal_in_view"], {"bearing_noise_deg": 10}, r"eval\.bearing_noise_deg=10 turns"),
    ],
)
def test_errors_a_checkpoints_inputs_cannot_carry_are_one_line(names, kwargs, message):
    with pytest.raises(IgnavError, match=message):
        LocatorErrors(names, **kwargs)
