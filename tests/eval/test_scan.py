"""The look-around of the camera-only stop (ignav.agent.scan): a full circle in place, the
detector read at every heading, and the policy resuming as if the scan had not happened."""

from __future__ import annotations

import dataclasses
import math

import pytest
from eval_fixtures import (
    constant_detector,
    gridhouse_envs,
    sample_few_episodes,
    save_tiny_checkpoint,
)

from ignav.agent import Agent
from ignav.agent.detector import load_detector_rule
from ignav.agent.scan import Scans, ScanSettings
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import rollout
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT


def test_a_scan_turns_a_full_circle_then_takes_the_held_move():
    scans = Scans(ScanSettings(policy_prob=0.2, cooldown=2))
    scans.reset([0])
    assert scans.before_move(0, TURN_RIGHT, policy_p=0.19, detector_p=0.9) == TURN_RIGHT
    assert scans.before_move(0, TURN_RIGHT, policy_p=0.2, detector_p=0.0) == TURN_LEFT
    turns = [scans.during(0, detected=False) for _ in range(11)]
    assert turns == [TURN_LEFT] * 11 and scans.scanning(0)  # twelve turns: back at the start
    assert scans.during(0, detected=False) == TURN_RIGHT and not scans.scanning(0)
    # Cooldown: two forward moves before the next scan may start.
    assert scans.before_move(0, MOVE_FORWARD, policy_p=0.9, detector_p=0.0) == MOVE_FORWARD
    assert scans.before_move(0, MOVE_FORWARD, policy_p=0.9, detector_p=0.0) == MOVE_FORWARD
    assert scans.before_move(0, TURN_RIGHT, policy_p=0.9, detector_p=0.0) == TURN_LEFT
    # The detector fires at the third heading of the scan: STOP there, nothing held any more.
    assert [scans.during(0, detected=d) for d in (False, False, True)] == [
        TURN_LEFT, TURN_LEFT, STOP,
    ]  # fmt: skip
    assert not scans.scanning(0) and scans.count[0] == 2
    scans.reset([0])
    assert scans.count[0] == 0 and scans.forwards[0] == 2


def test_a_scan_starts_from_the_detectors_probability_too_and_never_when_off():
    scans = Scans(ScanSettings(detector_prob=0.3, cooldown=0))
    scans.reset([4])
    assert scans.before_move(4, MOVE_FORWARD, policy_p=0.99, detector_p=0.29) == MOVE_FORWARD
    assert scans.before_move(4, MOVE_FORWARD, policy_p=0.0, detector_p=0.3) == TURN_LEFT
    assert not ScanSettings().active and ScanSettings(policy_prob=0.1).active
    # Privileged: wherever a STOP would succeed, whatever the probabilities say.
    oracle = Scans(ScanSettings(oracle=True, cooldown=0))
    oracle.reset([1])
    assert oracle.settings.active
    assert oracle.before_move(1, MOVE_FORWARD, policy_p=0.9, detector_p=0.9) == MOVE_FORWARD
    assert oracle.before_move(1, MOVE_FORWARD, 0.0, 0.0, near=True) == TURN_LEFT


@pytest.mark.parametrize(
    "settings, match",
    [
        ({"scan_policy_prob": 1.0}, r"scan_policy_prob=1\.0: give a probability in \[0, 1\)"),
        ({"scan_detector_prob": -0.1}, r"scan_detector_prob=-0\.1: give a probability"),
        ({"scan_cooldown": -1}, r"scan_cooldown=-1: give a number of forward moves >= 0"),
        ({"scan_oracle": "yes"}, r"scan_oracle='yes': give true or false"),
        ({"scan_cooldwn": 3}, r"unknown eval\.stop_detector setting\(s\) \['scan_cooldwn'\]"),
    ],
)
def test_bad_scan_settings_are_refused_in_one_line(settings, match):
    with pytest.raises(IgnavError, match=match):
        load_detector_rule(settings)


def _unsure(tmp_path, p: float) -> str:
    """A detector directory that says p everywhere."""
    return constant_detector(tmp_path / f"p{p:g}", math.log(p / (1 - p)))


def test_scans_stay_out_of_the_policys_context(tmp_path):
    module = load_learned_module(save_tiny_checkpoint(tmp_path / "run/checkpoints/last.ckpt"))
    make = gridhouse_envs(80)
    episodes = sample_few_episodes()[:2]
    plain = {"path": _unsure(tmp_path, 0.3), "threshold": 0.5}  # never fires
    base = rollout(
        Agent.from_config({"stop": "detector", "stop_detector": plain}, module), episodes, make, 1
    )
    scan = {**plain, "scan_detector_prob": 0.25, "scan_cooldown": 3}  # a scan wherever it may
    agent = Agent.from_config({"stop": "detector", "stop_detector": scan}, module)
    got = rollout(agent, episodes, make, 1)
    for b, g in zip(base, got, strict=True):
        # The first step is a scan; then a scan after every third forward move.
        assert g.actions[:12] == [TURN_LEFT] * 12
        policy, i, forwards = [], 0, 3
        while i < len(g.actions):
            if forwards >= 3:
                assert g.actions[i : i + 12] == [TURN_LEFT] * min(12, len(g.actions) - i)
                i, forwards = i + 12, 0
                continue
            policy.append(g.actions[i])
            forwards += g.actions[i] == MOVE_FORWARD
            i += 1
        # Without its scans, the episode is the plain rollout's, step for step.
        assert policy == b.actions[: len(policy)] and len(policy) < len(b.actions)
        assert g.path == b.path[: len(g.path)] and STOP not in g.actions


def test_the_privileged_trigger_scans_where_a_stop_would_succeed(tmp_path):
    module = load_learned_module(save_tiny_checkpoint(tmp_path / "run/checkpoints/last.ckpt"))
    make = gridhouse_envs(30)
    ep = sample_few_episodes()[0]
    at_goal = dataclasses.replace(ep, episode_id="at-goal", start_position=ep.goal_position)
    never = {"path": _unsure(tmp_path, 0.3), "threshold": 0.5, "scan_oracle": True}
    (got,) = rollout(
        Agent.from_config({"stop": "detector", "stop_detector": never}, module), [at_goal], make, 1
    )
    assert got.actions[:12] == [TURN_LEFT] * 12 and STOP not in got.actions  # it never fires
    sure = {**never, "path": _unsure(tmp_path, 0.9)}
    (got,) = rollout(
        Agent.from_config({"stop": "detector", "stop_detector": sure}, module), [at_goal], make, 1
    )
    assert got.actions == [STOP] and got.success == 1.0  # it fires before any scan
