"""The env protocol (ignav.sim.protocol, docs/ENV_PROTOCOL.md): the conformance check any backend
must pass (GridHouse does), `sim._target_` choosing the backend, and rollouts and collection that
run on a backend offering nothing but the protocol."""

from __future__ import annotations

import numpy as np
import pytest

from ignav.data.expert import run_expert
from ignav.errors import IgnavError
from ignav.eval.rollout import ExpertAgent, RandomAgent, make_env_factory, rollout
from ignav.sim.episodes import sample_episodes
from ignav.sim.protocol import conformance_problems, make_env
from ignav.task import DIFFICULTIES, PATH_TYPES

SIM = {"width": 32, "height": 32, "step_limits": {"easy": 60, "medium": 120, "hard": 120}}
ONLY = "env_backends.ProtocolOnlyEnv"


@pytest.fixture(scope="module")
def episodes():
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene

    scene = make_scene(200000)
    quotas = {(p, d): 1 for p in PATH_TYPES for d in DIFFICULTIES if d != "hard"}
    return sample_episodes(scene, NavGrid(scene), quotas, seed=3)


def test_gridhouse_conforms(episodes):
    assert conformance_problems(lambda: make_env(SIM), episodes) == []


def test_a_protocol_only_backend_conforms(episodes):
    assert conformance_problems(lambda: make_env({**SIM, "_target_": ONLY}), episodes) == []


@pytest.mark.parametrize(
    ("backend", "problem"),
    [
        ("env_backends.NoPoseEnv", "info lacks 'position'"),
        ("env_backends.OptimistEnv", "sensor('stop_would_succeed') said True just before"),
    ],
)
def test_a_backend_that_breaks_the_protocol_is_told_what(backend, problem, episodes):
    problems = conformance_problems(lambda: make_env({**SIM, "_target_": backend}), episodes)
    assert any(problem in p for p in problems), problems


def test_sim_target_chooses_the_backend():
    env = make_env_factory({**SIM, "_target_": ONLY})()
    assert type(env).__name__ == "ProtocolOnlyEnv" and not hasattr(env, "state")
    assert type(make_env_factory(SIM)()).__name__ == "GridHouseEnv"


@pytest.mark.parametrize("target", ["nowhere.Env", "ignav.sim.env.NoSuchEnv", "ignav.sim.env.math"])
def test_a_bad_sim_target_is_one_line(target):
    with pytest.raises(IgnavError, match=r"sim\._target_=") as err:
        make_env_factory({**SIM, "_target_": target})
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("agent", [ExpertAgent, lambda: RandomAgent(stop=False)])
def test_rollouts_read_only_the_protocol(agent, episodes):
    # The same episodes on GridHouse and on GridHouse behind the bare protocol: the same results.
    def run(sim):
        return [r.to_json() for r in rollout(agent(), episodes, make_env_factory(sim), 2, seed=5)]

    direct = run(SIM)
    assert run({**SIM, "_target_": ONLY}) == direct
    assert all(len(r["path"]) >= 1 for r in direct)


def test_collection_reads_only_the_protocol(episodes):
    spec = {"kind": "oracle"}
    runs = []
    for sim in (SIM, {**SIM, "_target_": ONLY}):
        env = make_env(sim)
        runs.append(
            [run_expert(env, ep, 0.1, np.random.default_rng(7), 0.25, spec) for ep in episodes]
        )
    for (frames_a, info_a, goal_a), (frames_b, info_b, goal_b) in zip(*runs, strict=True):
        assert info_a == info_b and np.array_equal(goal_a, goal_b)
        for key in frames_a:
            assert np.array_equal(np.asarray(frames_a[key]), np.asarray(frames_b[key])), key


def test_the_rollout_callbacks_take_sim_target_as_a_setting(tmp_path):
    # Hydra would otherwise instantiate the callbacks' `sim: ${sim}` into an env object.
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    from ignav import CONF_DIR
    from ignav.utils.instantiate import make_callbacks

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=["+experiment=smoke", "callbacks=online_eval", f"+sim._target_={ONLY}",
                       f"paths.output_dir={tmp_path}"],
            return_hydra_config=True,
        )  # fmt: skip
    HydraConfig().set_config(cfg)
    sims = [cb.sim for cb in make_callbacks(cfg.callbacks) if hasattr(cb, "sim")]
    assert len(sims) == 2
    for sim in sims:
        assert type(sim) is dict and sim["_target_"] == ONLY
        assert type(make_env_factory(sim)()).__name__ == "ProtocolOnlyEnv"
