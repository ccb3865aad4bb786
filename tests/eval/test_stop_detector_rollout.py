"""`eval.stop=detector`: a rollout STOPs on the stop detector's word, and only on it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from eval_fixtures import (
    DETECTOR_ARCH,
    constant_detector,
    gridhouse_envs,
    sample_few_episodes,
    save_tiny_checkpoint,
)

from ignav.agent import Agent, eval_settings
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import rollout
from ignav.models.stop_detector import build_detector, load_detector, save_detector
from ignav.task import STOP


def _sure(tmp_path, bias: float) -> str:
    """A detector directory whose word is the same everywhere: yes (bias > 0) or no."""
    return constant_detector(tmp_path / f"bias{bias:+g}", bias)


def test_rollouts_stop_on_the_detectors_word_only(tmp_path):
    module = load_learned_module(save_tiny_checkpoint(tmp_path / "run/checkpoints/last.ckpt"))
    make = gridhouse_envs(20)
    episodes = sample_few_episodes()
    at_goal = dataclasses.replace(
        episodes[0], episode_id="at-goal", start_position=episodes[0].goal_position,
        start_heading=episodes[0].goal_heading + math.pi,
    )  # fmt: skip
    yes = {"path": _sure(tmp_path, 20.0), "threshold": 0.5}
    got = rollout(
        Agent.from_config({"stop": "detector", "stop_detector": yes}, module),
        [at_goal, *episodes],
        make,
        2,
        seed=3,
    )
    # "Inside the region" everywhere: every episode STOPs at its first step, and only the one that
    # starts at its goal succeeds (facing away: the detector, not the simulator, decided).
    assert [r.actions for r in got] == [[STOP]] * (1 + len(episodes))
    assert [r.success for r in got] == [1.0] + [0.0] * len(episodes)
    no = {"path": _sure(tmp_path, -20.0)}
    never = rollout(
        Agent.from_config({"stop": "detector", "stop_detector": no}, module),
        [at_goal],
        make,
        2,
        seed=3,
    )
    assert STOP not in never[0].actions and never[0].truncated
    # The threshold is the detector's probability: 0.5 for a zero logit reaches a 0.5 threshold.
    half = {"path": _sure(tmp_path, 0.0), "threshold": 0.5}
    assert rollout(
        Agent.from_config({"stop": "detector", "stop_detector": half}, module),
        [at_goal],
        make,
        1,
        seed=3,
    )[0].actions == [STOP]
    # n consecutive steps: a detector that always says so STOPs at the n-th step.
    for n in (2, 3):
        agent = Agent.from_config({"stop": "detector", "stop_detector": {**yes, "n": n}}, module)
        run = rollout(agent, [at_goal, episodes[0]], make, 2, seed=3)
        assert [len(r.actions) for r in run] == [n, n] and all(r.called_stop for r in run)
    with pytest.raises(IgnavError, match=r"eval\.stop_detector\.n=0: give an integer >= 1"):
        Agent.from_config({"stop": "detector", "stop_detector": {**yes, "n": 0}}, module)
    with pytest.raises(IgnavError, match=r"needs eval\.stop_detector\.path"):
        Agent.from_config({"stop": "detector"}, module)
    with pytest.raises(IgnavError, match=r"threshold=1\.0: give a probability"):
        Agent.from_config({"stop": "detector", "stop_detector": {**yes, "threshold": 1.0}}, module)
    with pytest.raises(IgnavError, match=r"unknown eval\.stop_detector setting\(s\) \['thresh'\]"):
        Agent.from_config({"stop": "detector", "stop_detector": {"thresh": 0.5}}, module)


@pytest.mark.parametrize("detector_size", [32, 64])  # 32: it shares the policy's preprocessing
def test_a_goal_fused_rollout_encodes_and_detects_as_the_networks_do_on_the_image_pairs(
    tmp_path, detector_size
):
    # The agent preprocesses each goal image once per episode (and each view once per step where
    # the detector preprocesses alike): the same numbers as the networks on the raw image pairs.
    fused = ["encoder=fused_cnn", "encoder.dim=16", "encoder.layers=[[8,4,4],[8,3,2]]",
             "encoder.image_size=32"]  # fmt: skip
    module = load_learned_module(save_tiny_checkpoint(tmp_path / "run/last.ckpt", fused))
    torch.manual_seed(0)
    save_detector(
        build_detector({**DETECTOR_ARCH, "image_size": detector_size}), tmp_path / "d", {}
    )
    settings = eval_settings(stop="detector", stop_detector={"path": str(tmp_path / "d")})
    agent = Agent.from_config(settings, module)
    rng = np.random.default_rng(0)
    views = rng.integers(0, 256, (5, 3, 128, 128, 3), dtype=np.uint8)  # [step 0..3 + goal, slot]
    slots = [0, 1, 2]
    agent.reset({"slot": slots, "seed": [0, 1, 2], "goal_rgb": list(views[4])})
    goals = torch.from_numpy(views[4])
    detector, _ = load_detector(str(tmp_path / "d"))
    for step in range(2):
        probs, obs_x = agent._detector_probs(list(views[step]), slots)
        torch.testing.assert_close(probs, detector.prob(torch.from_numpy(views[step]), goals))
        assert (obs_x is not None) == (detector_size == 32)
        feats = agent._encode(list(views[step]), slots, obs_x)
        torch.testing.assert_close(feats, module.encode(torch.from_numpy(views[step]), goals))
