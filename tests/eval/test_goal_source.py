"""Camera inputs online: `eval.goal_source=tracker` (a privileged-pose policy tested on the camera),
`goal_estimate` and `goal_tracked` policies, and their one-line refusals."""

from __future__ import annotations

import numpy as np
import pytest
from eval_fixtures import gridhouse_envs, sample_few_episodes, save_tiny_checkpoint

from ignav.agent import Agent
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import rollout
from ignav.localize.base import GoalEstimate


def _module(tmp_path_factory, inputs: str):
    path = tmp_path_factory.mktemp(inputs) / "run/checkpoints/last.ckpt"
    return load_learned_module(save_tiny_checkpoint(path, [f"model.inputs=[{inputs}]"]))


@pytest.fixture(scope="module")
def pose_in_view(tmp_path_factory):
    return _module(tmp_path_factory, "goal_pose_in_view")


@pytest.fixture(scope="module")
def estimate(tmp_path_factory):
    return _module(tmp_path_factory, "goal_estimate")


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    path = tmp_path_factory.mktemp("plain") / "run/checkpoints/last.ckpt"
    return load_learned_module(save_tiny_checkpoint(path))


class _Fixed:
    """Says the goal stands 2 m ahead and 1 m to the left, facing back, in every view."""

    def estimate(self, goal_rgb, rgb):
        n = len(rgb)
        return GoalEstimate(
            np.full(n, 0.5), np.full(n, np.arctan2(1, 2)), np.full(n, np.sqrt(5)),
            np.ones(n), np.full(n, np.pi),
        )  # fmt: skip


def test_a_pose_policy_on_the_tracker_reads_no_privileged_sensor(pose_in_view):
    sim = Agent.from_config({}, pose_in_view)
    assert "step_inputs" in sim.sensors  # the simulator's pose
    agent = Agent.from_config({"goal_source": "tracker"}, pose_in_view, name="cam")
    assert agent.sensors == {} and agent.camera_inputs == ["goal_pose_in_view"]
    results = rollout(agent, sample_few_episodes()[:2], gridhouse_envs(12), batch_size=2, seed=0)
    assert len(results) == 2 and agent.timings["localize"] > 0


def test_the_tracker_fills_the_pose_rows_the_policy_reads(pose_in_view):
    agent = Agent.from_config({"goal_source": "tracker"}, pose_in_view)
    agent.tracking.localizer = _Fixed()
    seen = []
    real = agent.inference.select_action

    def spy(slots, feats, extra=None, **kw):
        seen.append(extra.numpy().copy())
        return real(slots, feats, extra, **kw)

    agent.inference.select_action = spy
    img = np.zeros((128, 128, 3), np.uint8)
    agent.reset({"slot": [0], "seed": [0], "goal_rgb": [img], "rgb": [img]})
    agent.select_action({"slot": [0], "rgb": [img]})
    # goal_pose_in_view of a goal at (2, 1) m facing back: / 5 m, bearing, heading, bit
    b = np.arctan2(1, 2)
    want = [0.4, 0.2, np.sqrt(5) / 5, np.cos(b), np.sin(b), -1.0, 0.0, 1.0]
    np.testing.assert_allclose(seen[0][0], want, atol=1e-6)


def test_a_goal_estimate_policy_reads_its_localiser(estimate):
    agent = Agent.from_config({}, estimate, name="ge")
    assert agent.sensors == {} and agent.tracking.localizer.name == "geometric"
    results = rollout(agent, sample_few_episodes()[:1], gridhouse_envs(6), batch_size=1, seed=0)
    assert len(results) == 1


def test_refusals_are_one_line(plain, pose_in_view, estimate):
    with pytest.raises(IgnavError, match=r"eval.goal_source=tracker fills a goal-pose input, but"):
        Agent.from_config({"goal_source": "tracker"}, plain)
    with pytest.raises(IgnavError, match=r"eval.goal_source='tracer': choose null"):
        Agent.from_config({"goal_source": "tracer"}, pose_in_view)
    with pytest.raises(IgnavError, match=r"eval.bearing_noise_deg has nothing to act on"):
        Agent.from_config({"goal_source": "tracker", "bearing_noise_deg": 5}, pose_in_view)
    with pytest.raises(IgnavError, match=r"eval.goal_source=tracker needs a goal localiser"):
        Agent.from_config({"goal_source": "tracker", "tracking": {"localizer": None}}, pose_in_view)
    with pytest.raises(
        IgnavError,
        match=r"eval.tracking.localizer=learned but this goal_estimate policy was trained with "
        r"model.localizer=geometric",
    ):
        Agent.from_config({"stop": "tracking", "tracking": {"localizer": "learned"}}, estimate)
    estimate.hparams["localizer_key"] = "geometric-0123456789"
    try:
        with pytest.raises(IgnavError, match=r"trained on localiser geometric-0123456789, but"):
            Agent.from_config({}, estimate)
    finally:
        estimate.hparams["localizer_key"] = None


def test_evaluate_follows_a_runs_camera_only_test_unless_the_command_line_says(tmp_path):
    from omegaconf import OmegaConf

    from ignav.eval.checkpoints import follow_checkpoint_eval

    run = tmp_path / "run"
    run.mkdir()
    trained = {"stop": "tracking", "goal_source": None, "tracking": {"radius": 0.5}}
    OmegaConf.save(OmegaConf.create({"eval": trained}), run / "config.yaml")

    def composed():
        ev = {"stop": "sample", "goal_source": None, "tracking": {"radius": 0.75}}
        return OmegaConf.create({"agent": "learned", "ckpt_path": str(run), "eval": ev})

    cfg = composed()
    assert follow_checkpoint_eval(cfg, []) == ["eval.stop=tracking", "eval.tracking={...}"]
    assert cfg.eval.stop == "tracking" and cfg.eval.tracking.radius == 0.5
    cfg = composed()
    assert follow_checkpoint_eval(cfg, ["eval.stop=sample"]) == ["eval.tracking={...}"]
    assert cfg.eval.stop == "sample"
    # a run trained before a tracking setting existed: the new one keeps its composed value
    cfg = composed()
    cfg.eval.tracking.reacquire = True
    follow_checkpoint_eval(cfg, [])
    assert cfg.eval.tracking.radius == 0.5 and cfg.eval.tracking.reacquire is True
    OmegaConf.save(
        OmegaConf.create({"eval": {**trained, "tracking": {"radius": 0.75}}}), run / "config.yaml"
    )
    assert follow_checkpoint_eval(composed(), []) == ["eval.stop=tracking"]  # the same tracking
    OmegaConf.save(OmegaConf.create({"eval": {"stop": "sample"}}), run / "config.yaml")
    cfg = composed()
    assert follow_checkpoint_eval(cfg, []) == []  # not a camera-only test recipe: as composed
    assert cfg.eval.tracking.radius == 0.75


def test_every_table_of_a_tracker_run_says_it_is_camera_only(pose_in_view):
    from omegaconf import OmegaConf

    from ignav.eval.online import camera_notes
    from ignav.eval.tables import full_markdown

    cfg = OmegaConf.create(
        {"eval": {"goal_source": "tracker", "tracking": {"localizer": "geometric"}}}
    )
    cam = Agent.from_config({"goal_source": "tracker"}, pose_in_view, name="ours")
    sim = Agent.from_config({}, pose_in_view, name="sim")
    notes = camera_notes(cfg, [("ours", cam, None), ("sim", sim, None)])
    assert len(notes) == 1 and notes[0].startswith("ours: camera only at test")
    assert "localiser geometric" in notes[0]
    assert camera_notes(cfg, [("sim", sim, None)]) == []
    lines = full_markdown({}, notes=notes).splitlines()
    assert lines[0] == "# Online evaluation" and lines[2] == f"> {notes[0]}"
    assert "camera only" not in full_markdown({})
