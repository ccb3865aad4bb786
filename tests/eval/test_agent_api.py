"""The agent API (ignav.agent.Agent): one constructor from the `eval` group, batched observation
dicts in, privileged signals only as the observation keys it names."""

from __future__ import annotations

import numpy as np
import pytest
from eval_fixtures import (
    constant_detector,
    save_tiny_checkpoint,
)

from ignav.agent import Agent, eval_settings
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.task import STOP


@pytest.fixture(scope="module")
def module(tmp_path_factory):
    path = tmp_path_factory.mktemp("agent") / "run/checkpoints/last.ckpt"
    return load_learned_module(save_tiny_checkpoint(path))


@pytest.mark.parametrize(
    "stop, keys",
    [
        ("sample", set()),
        ("argmax", set()),
        ("oracle", {"stop_would_succeed"}),
        ("oracle_view", {"at_goal"}),
        ("oracle_seen", {"goal_overlap", "stop_would_succeed"}),
    ],
)
def test_the_agent_names_the_sensors_its_stop_rule_reads(module, stop, keys):
    agent = Agent.from_config({"stop": stop}, module)
    assert set(agent.sensors) == keys
    assert all(name == key and kw == {} for key, (name, kw) in agent.sensors.items())
    assert agent.env_members == ()


def test_the_scans_privileged_trigger_asks_for_its_sensor(module, tmp_path):
    detector = constant_detector(tmp_path / "d", -2.0)
    plain = eval_settings(stop="detector", stop_detector={"path": detector})
    assert Agent.from_config(plain, module).sensors == {}
    oracle = eval_settings(stop="detector", stop_detector={"path": detector, "scan_oracle": True})
    assert set(Agent.from_config(oracle, module).sensors) == {"stop_would_succeed"}


def test_an_oracle_stop_reads_the_observation_key_and_nothing_else(module):
    agent = Agent.from_config({"stop": "oracle_view"}, module, name="spy")
    rng = np.random.default_rng(0)
    views = rng.integers(0, 256, (2, 2, 64, 64, 3), dtype=np.uint8)
    agent.reset({"slot": [0, 1], "seed": [1, 2], "goal_rgb": list(views[0])})
    actions = agent.select_action({"slot": [0, 1], "rgb": list(views[1]), "at_goal": [True, False]})
    assert actions[0] == STOP and actions[1] != STOP
    with pytest.raises(KeyError, match="at_goal"):  # no env to fall back on
        agent.select_action({"slot": [0], "rgb": [views[1][0]]})


def test_from_config_refuses_bad_settings_in_one_line(module):
    with pytest.raises(IgnavError, match=r"eval\.stop must be one of sample"):
        Agent.from_config({"stop": "never"}, module)
    with pytest.raises(IgnavError, match=r"eval\.inputs=\['goal_pose'\] but this checkpoint"):
        Agent.from_config({"inputs": ["goal_pose"]}, module)
    with pytest.raises(IgnavError, match=r"in_view_probe_threshold=1\.5"):
        Agent.from_config({"in_view_probe_threshold": 1.5}, module)
