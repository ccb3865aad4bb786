"""A GCBC checkpoint (tiny encoder, untrained weights) rolled out in the simulator and by the CLI."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch
from app_runner import run_app
from eval_fixtures import ROOT, gridhouse_envs, sample_few_episodes, save_tiny_checkpoint

from ignav.agent import Agent
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import rollout
from ignav.sim.step_inputs import env_overlap
from ignav.sim.visibility import overlap_seen


@pytest.fixture(scope="module")
def tiny_ckpt(tmp_path_factory):
    return save_tiny_checkpoint(tmp_path_factory.mktemp("run") / "checkpoints" / "last.ckpt")


@pytest.fixture(scope="module")
def gru_ckpt(tmp_path_factory):
    # A BC-GRU as small as the smoke experiment's Transformer.
    gru = ["model=gru", "model.policy.d_model=32", "model.policy.feature_hidden=64"]
    return save_tiny_checkpoint(tmp_path_factory.mktemp("gru") / "checkpoints" / "last.ckpt", gru)


@pytest.fixture(scope="module")
def few_episodes():
    return sample_few_episodes()


@pytest.mark.parametrize("ckpt", ["tiny_ckpt", "gru_ckpt"])
def test_learned_agent_batch_size_independent(ckpt, few_episodes, request):
    module = load_learned_module(request.getfixturevalue(ckpt))
    make = gridhouse_envs(30)

    def run(bs, k=2):
        agent = Agent.from_config({"sampling": {"k": k}}, module)
        return [(r.actions, r.spl) for r in rollout(agent, few_episodes, make, bs, seed=11)]

    base = run(1)
    assert run(4) == base
    # Greedy decoding needs no randomness at all: one run equals another with another batch size.
    assert run(1, k=1) == run(3, k=1)
    assert run(1, k=1) != base


def test_context_length_from_checkpoint_and_too_long(tiny_ckpt):
    module = load_learned_module(tiny_ckpt)
    assert Agent.from_config({}, module).T == module.context_length == 8
    assert Agent.from_config({"online": {"context_length": 4}}, module).T == 4
    with pytest.raises(IgnavError, match="positions"):
        Agent.from_config({"online": {"context_length": 9}}, module)


def test_directory_resolves_to_last_ckpt(tiny_ckpt):
    run_dir = tiny_ckpt.parent.parent
    assert type(load_learned_module(run_dir)).__name__ == "GCBCModule"


def _evaluate(tmp_path, *args):
    base = ["logger=none", "progress=false", "num_threads=1", "video.num_episodes=0"]
    return run_app("ignav.evaluate", *base, f"hydra.run.dir={tmp_path}/run", *args, cwd=ROOT)


def test_cli_checkpoint_rows_and_errors(tmp_path, tiny_ckpt, gru_ckpt, few_episodes):
    from ignav.sim.episodes import save_episodes

    eps = tmp_path / "eps.json.gz"
    save_episodes(eps, few_episodes[:2])
    proc = _evaluate(
        tmp_path, f"ckpts={{ours: {tiny_ckpt}, BC-GRU: {gru_ckpt}}}", "baselines=[expert]",
        f"episodes={eps}", "eval.sampling.k=1", "sim.step_limits.easy=20", "sim.step_limits.medium=20",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    md = (tmp_path / "run" / "results.md").read_text()
    assert all(f"| {label} |" in md for label in ("ours", "BC-GRU", "expert"))
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [a["checkpoint"] for a in summary["agents_spec"]] == [
        str(tiny_ckpt),
        str(gru_ckpt),
        None,
    ]
    proc = _evaluate(
        tmp_path, f"ckpt_path={tiny_ckpt}", f"episodes={eps}", "eval.online.context_length=64"
    )
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")
    assert "context_length=64" in proc.stderr


def test_camera_mismatch_with_the_run_is_reported(tmp_path, tiny_ckpt):
    from ignav.eval.checkpoints import warn_sim_mismatch

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text("sim: {width: 128, height: 128, hfov_deg: 90.0}\n")
    ckpt = run / "checkpoints" / "last.ckpt"
    assert warn_sim_mismatch(ckpt, {"width": 128, "height": 128, "hfov_deg": 90.0}, "ours") == []
    diffs = warn_sim_mismatch(ckpt, {"width": 64, "height": 128, "hfov_deg": 90.0}, "ours")
    assert diffs == ["sim.width=64 (trained with 128)"]


@pytest.fixture(scope="module")
def inputs_ckpts(tmp_path_factory):
    """A Transformer with the privileged goal pose and a GRU with both inputs and episode state."""
    root = tmp_path_factory.mktemp("inputs")
    tf = save_tiny_checkpoint(
        root / "tf" / "checkpoints" / "last.ckpt", ["model.inputs=[goal_pose]"]
    )
    gru = ["model=gru", "model.policy.d_model=32", "model.policy.feature_hidden=64"]
    gru += ["model.inputs=[goal_pose,collided]", "model.episode_state=true"]
    return tf, save_tiny_checkpoint(root / "gru" / "checkpoints" / "last.ckpt", gru)


def test_rollouts_fill_the_checkpoints_inputs_from_the_env(inputs_ckpts, few_episodes):
    from ignav.sim.step_inputs import env_step_inputs

    make = gridhouse_envs(12)
    for ckpt, names in zip(inputs_ckpts, (["goal_pose"], ["goal_pose", "collided"])):
        module = load_learned_module(ckpt)
        assert module.inputs == names  # what the checkpoint recorded
        agent = Agent.from_config({"sampling": {"k": 1}}, module)
        assert agent.inference.episode_state == (names != ["goal_pose"])
        seen = []
        select = agent.inference.select_action

        def spy(slots, feats, extra, select=select, seen=seen):
            seen.append(extra.clone())
            return select(slots, feats, extra)

        agent.inference.select_action = spy
        results = rollout(agent, few_episodes[:2], make, batch_size=2, seed=3)
        env = make()
        env.reset(options={"episode": few_episodes[0]})
        torch.testing.assert_close(seen[0][0], torch.from_numpy(env_step_inputs(names, env)))
        # Batch size does not change an episode's outcome with extra inputs and carried state.
        again = rollout(
            Agent.from_config({"sampling": {"k": 1}}, module),
            few_episodes[:2],
            make,
            batch_size=1,
            seed=3,
        )
        assert [r.actions for r in again] == [r.actions for r in results]


def test_privileged_inputs_for_a_checkpoint_trained_without_them_are_refused(tiny_ckpt):
    module = load_learned_module(tiny_ckpt)
    assert Agent.from_config({"inputs": []}, module).inputs == []
    with pytest.raises(
        IgnavError, match=r"trained with model\.inputs=\[\].*model\.inputs=\[goal_pose\]"
    ):
        Agent.from_config({"inputs": ["goal_pose"]}, module)


def test_bearing_noise_turns_the_goal_pose_input_reproducibly(
    inputs_ckpts, few_episodes, tiny_ckpt
):
    from ignav.sim.step_inputs import env_step_inputs, turn_goal_bearing

    make = gridhouse_envs(6)
    module = load_learned_module(inputs_ckpts[0])  # model.inputs=[goal_pose]

    def first_inputs(noise):
        agent, seen = (
            Agent.from_config({"sampling": {"k": 1}, "bearing_noise_deg": noise}, module),
            [],
        )
        select = agent.inference.select_action

        def spy(slots, feats, extra):
            seen.append(extra.clone())
            return select(slots, feats, extra)

        agent.inference.select_action = spy
        rollout(agent, few_episodes[:1], make, batch_size=1, seed=3)
        return seen[0][0].numpy()

    exact, noisy = first_inputs(0.0), first_inputs(30.0)
    assert np.array_equal(noisy, first_inputs(30.0))  # one RNG per episode, from its seed
    # The noisy input is the exact one turned about the agent: same distance and goal heading.
    angle = np.arctan2(noisy[4], noisy[3]) - np.arctan2(exact[4], exact[3])
    np.testing.assert_allclose(noisy, turn_goal_bearing(exact, ["goal_pose"], angle), atol=1e-5)
    assert abs(np.sin(angle)) > 1e-3 and noisy[2] == exact[2] and (noisy[5:] == exact[5:]).all()
    env = make()
    env.reset(options={"episode": few_episodes[0]})
    np.testing.assert_allclose(exact, env_step_inputs(["goal_pose"], env))
    with pytest.raises(IgnavError, match=r"eval\.bearing_noise_deg=20.*model\.inputs=\[\]"):
        Agent.from_config({"bearing_noise_deg": 20}, load_learned_module(tiny_ckpt))
    # The detector's errors are refused for a checkpoint without an in-view input, naming the fix.
    with pytest.raises(IgnavError, match=r"eval\.in_view_miss model a goal detector.*goal_pose"):
        Agent.from_config({"in_view_miss": 0.5}, module)
    with pytest.raises(
        IgnavError, match=r"eval\.bearing_noise_kind='walk': choose step or episode"
    ):
        Agent.from_config({"bearing_noise_deg": 30, "bearing_noise_kind": "walk"}, module)


def test_oracle_stop_stops_exactly_when_a_stop_would_succeed(tiny_ckpt, few_episodes):
    from ignav.models.inference import PolicyInference, action_rule
    from ignav.task import STOP

    module = load_learned_module(tiny_ckpt)
    make = gridhouse_envs(60)
    # An episode that starts at its goal stops at once. In every episode, replayed, the agent
    # STOPs at the first step where a STOP would succeed, and only there (wherever an untrained
    # policy happens to walk).
    at_goal = dataclasses.replace(
        few_episodes[0], episode_id="at-goal", start_position=few_episodes[0].goal_position
    )
    episodes = [at_goal, *few_episodes]
    results = rollout(
        Agent.from_config({"sampling": {"k": 2}, "stop": "oracle"}, module),
        episodes,
        make,
        2,
        seed=3,
    )
    assert results[0].actions == [STOP] and results[0].success == 1.0
    env = make()
    for ep, r in zip(episodes, results, strict=True):
        env.reset(options={"episode": ep})
        would = []
        for a in r.actions:
            would.append(env.stop_would_succeed)
            env.step(a)
        assert [a == STOP for a in r.actions] == would[: len(r.actions)]
        assert r.success == float(r.called_stop)
    # oracle_view stops only in the STOP region (StopRegion(): within 0.75 m, heading within 30 degrees
    # of the goal's): at the goal facing its heading at once; facing away, not at the first step,
    # and any later STOP succeeds.
    facing = dataclasses.replace(at_goal, start_heading=at_goal.goal_heading)
    away = dataclasses.replace(
        at_goal, episode_id="away", start_heading=at_goal.goal_heading + math.pi
    )
    got = rollout(
        Agent.from_config({"sampling": {"k": 2}, "stop": "oracle_view"}, module),
        [facing, away],
        make,
        2,
        seed=3,
    )
    assert got[0].actions == [STOP] and got[0].success == 1.0
    assert got[1].actions[0] != STOP and got[1].called_stop == bool(got[1].success)
    # oracle_seen stops where a STOP would succeed, but only once the goal image's content has been
    # in view this episode: at the goal facing away it walks on; replayed, every episode STOPs at
    # the first step that is both.
    seen_eps = [facing, away, *few_episodes]
    got = rollout(
        Agent.from_config({"sampling": {"k": 2}, "stop": "oracle_seen"}, module),
        seen_eps,
        make,
        2,
        seed=3,
    )
    assert got[0].actions == [STOP] and got[1].actions[0] != STOP
    env.reset(options={"episode": away})  # the case the rule must tell from oracle's
    assert env.stop_would_succeed and not overlap_seen(env_overlap(env))
    for ep, r in zip(seen_eps, got, strict=True):
        env.reset(options={"episode": ep})
        seen, want = False, []
        for a in r.actions:
            seen = seen or bool(overlap_seen(env_overlap(env)))
            want.append(seen and env.stop_would_succeed)
            env.step(a)
        assert [a == STOP for a in r.actions] == want
        assert r.called_stop == bool(r.success)
    for r in results:
        assert STOP not in r.actions[:-1]
        assert r.success == float(r.min_distance_to_goal < 1.0)  # SIM_CFG's success distance
        assert r.failure not in ("missed_stop",) and not str(r.failure).startswith("premature")
        assert r.called_stop == bool(r.success)
    # Against the same policy's own stops, a hand-made case: a row at the goal STOPs without
    # drawing, a row elsewhere never STOPs though STOP has the largest logit.
    rule = action_rule(4, 1.0, "oracle")
    logits = torch.tensor([[5.0, 1.0, 0.5, 0.2]]).repeat(2, 1)
    gens = [torch.Generator().manual_seed(i) for i in range(2)]
    state = gens[0].get_state()
    for _ in range(30):
        out = rule(logits, gens, at_goal=[True, False])
        assert out[0] == STOP and out[1] != STOP
    assert torch.equal(gens[0].get_state(), state)
    # Called without `at_goal` (no simulator at hand) it is one clear error.
    dim = int(module.encoder.dim)
    inference = PolicyInference(module.policy, rule=rule)
    inference.reset([0], torch.zeros(1, dim), [0])
    with pytest.raises(
        IgnavError, match=r"eval\.stop=oracle \(and oracle_view, oracle_seen\) reads the simulator"
    ):
        inference.select_action([0], torch.zeros(1, dim))
