"""The goal-in-view probe: its figures, fit -> directory -> load, refusals, and a rollout reading
its bit instead of the simulator's."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from eval_fixtures import gridhouse_envs, sample_few_episodes, save_tiny_checkpoint

from ignav.analysis.in_view_probe import detection_figures, fit
from ignav.errors import IgnavError
from ignav.models.in_view import load_probe


def test_detection_figures_match_a_hand_computed_case():
    said = np.array([1, 1, 0, 0, 1], bool)
    seen = np.array([1, 0, 1, 0, 0], bool)
    f = detection_figures(said, seen)
    # 1 hit of 3 said and 2 seen; 2 false alarms among 3 out-of-view frames; 2 of 5 right.
    assert f["precision"] == pytest.approx(1 / 3) and f["recall"] == pytest.approx(1 / 2)
    assert f["f1"] == pytest.approx(0.4) and f["false_alarm"] == pytest.approx(2 / 3)
    assert f["accuracy"] == pytest.approx(0.4)


@pytest.fixture(scope="module")
def probe_dir(tiny_data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("probe") / "p"
    manifest = fit(tiny_data_dir, out, epochs=2, hidden=16, progress=False, command="test")
    return out, manifest


def test_fit_writes_a_probe_chosen_on_val_that_loads(probe_dir):
    out, manifest = probe_dir
    assert len(manifest["history"]) == 2 and manifest["command"] == "test"
    best = max(manifest["history"], key=lambda h: h["f1"])
    assert manifest["chosen_on_val"] == best
    assert 0 < manifest["in_view_share"]["train"] < 1  # both labels were trained on
    probe, again = load_probe(out, manifest["encoder_key"])
    assert again["dim"] == probe.dim and probe.hidden == 16
    x = torch.zeros(3, probe.dim)
    assert probe(x, x).shape == (3,) and probe.in_view(x, x).dtype == torch.bool
    # The threshold is a probability: "in view" above it, so a lower one says it more often.
    x = torch.randn(200, probe.dim)
    p = torch.sigmoid(probe(x, x))
    for t in (0.1, 0.5, 0.9):
        assert torch.equal(probe.in_view(x, x, t), p > t)


def test_bad_probe_input_is_one_line_and_writes_nothing(probe_dir, tiny_data_dir, tmp_path):
    out, manifest = probe_dir
    with pytest.raises(IgnavError, match=r"fitted on features .* but this checkpoint's encoder"):
        load_probe(out, "another-key")
    with pytest.raises(IgnavError, match=r"no probe\.pt \+ manifest\.json there; fit one"):
        load_probe(tmp_path / "missing", manifest["encoder_key"])
    with pytest.raises(IgnavError, match=r"--key 'nope' is not cached in both train and val"):
        fit(tiny_data_dir, tmp_path / "a", key="nope", progress=False)
    with pytest.raises(IgnavError, match=r"no store .*train\.zarr"):
        fit(tmp_path, tmp_path / "b", progress=False)
    with pytest.raises(IgnavError, match="--epochs"):
        fit(tiny_data_dir, tmp_path / "c", epochs=0, progress=False)
    with pytest.raises(
        IgnavError, match="--input goal_pose: choose one of goal_in_view, goal_overlap"
    ):
        fit(tiny_data_dir, tmp_path / "d", progress=False, bit="goal_pose")
    assert not any((tmp_path / n).exists() for n in "abcd")


def test_a_rollout_reads_its_in_view_bit_from_the_probe(probe_dir, tmp_path, tiny_ckpt_dir):
    from ignav.agent import Agent
    from ignav.eval.checkpoints import load_learned_module
    from ignav.eval.rollout import rollout

    out, _ = probe_dir
    ckpt = save_tiny_checkpoint(
        tmp_path / "ck" / "last.ckpt", ["model.inputs=[goal_in_view,collided]"]
    )
    module = load_learned_module(ckpt)
    make = gridhouse_envs(5)
    episodes = sample_few_episodes()[:2]
    for answer in (True, False):
        agent = Agent.from_config({"sampling": {"k": 1}, "in_view_probe": str(out)}, module)
        agent.probe.in_view = lambda f, g, t, answer=answer: torch.full((len(f),), answer)
        seen, select = [], agent.inference.select_action

        def spy(slots, feats, extra, select=select, seen=seen):
            seen.append(extra.clone())
            return select(slots, feats, extra)

        agent.inference.select_action = spy
        rollout(agent, episodes, make, batch_size=2, seed=0)
        bits = torch.cat(seen)[:, 0]
        assert (bits == float(answer)).all()  # the probe's word, whatever the simulator's
    with pytest.raises(IgnavError, match=r"eval\.in_view_probe_threshold=1\.0: give a probability"):
        Agent.from_config({"in_view_probe": str(out), "in_view_probe_threshold": 1.0}, module)
    # A checkpoint without goal_in_view, or with a bearing input, refuses the probe.
    for names in ([], ["goal_bearing_in_view"]):
        other = load_learned_module(tiny_ckpt_dir(names))
        with pytest.raises(
            IgnavError, match=r"eval\.in_view_probe: a probe of goal_in_view gives the bit of"
        ):
            Agent.from_config({"in_view_probe": str(out)}, other)


@pytest.fixture
def tiny_ckpt_dir(tmp_path):
    def make(names):
        path = tmp_path / "_".join(names or ["none"]) / "last.ckpt"
        return save_tiny_checkpoint(path, [f"model.inputs=[{','.join(names)}]"])

    return make


def _probe_says(out, key, data_dir) -> np.ndarray:
    """float32 [N]: the probe's bit for each train frame, from its cached features and goal's."""
    from ignav.data.features_cache import load_features
    from ignav.data.store import TrajectoryStore

    store = TrajectoryStore.open(data_dir / "train.zarr")
    frames, goals = load_features(store, key)
    episode = store.read_frames("episode_index", 0, store.num_frames)
    probe, _ = load_probe(out, key)
    said = probe.in_view(torch.from_numpy(frames), torch.from_numpy(goals[episode])).numpy()
    return said.astype(np.float32)


def _datamodule(data_dir, key, probe, inputs, **settings):
    """The training datamodule of `datamodule.in_view_probe=<probe>` (`ignav.training`'s: the
    probe's bits computed there, handed to the datamodule as data)."""
    from omegaconf import OmegaConf

    from ignav.training import make_datamodule

    dm_cfg = OmegaConf.create(
        {"_target_": "ignav.data.datamodule.TrajectoryDataModule", "dir": str(data_dir),
         "in_view_probe": None if probe is None else str(probe), **settings}
    )  # fmt: skip
    return make_datamodule(dm_cfg, encoder_key=key, inputs=list(inputs))


def test_training_frames_take_their_in_view_bit_from_the_probe(probe_dir, tiny_data_dir):
    out, manifest = probe_dir
    key = manifest["encoder_key"]
    names = ["collided", "goal_in_view"]
    dm = _datamodule(tiny_data_dir, key, out, names)
    values = dm.dataset("train").step_inputs.numpy()
    np.testing.assert_array_equal(values[:, 1], _probe_says(out, key, tiny_data_dir))
    sim = _datamodule(tiny_data_dir, key, None, names).dataset("train").step_inputs
    np.testing.assert_array_equal(values[:, 0], sim[:, 0].numpy())  # collided is untouched
    with pytest.raises(IgnavError, match=r"^datamodule\.in_view_probe=.*missing: no probe\.pt"):
        _datamodule(tiny_data_dir, key, str(out) + "missing", names)
    for kwargs, message in (
        ({"inputs": ["goal_bearing_in_view"]}, r"model\.inputs=\[goal_bearing_in_view\]"),
        ({"inputs": ["goal_in_view"], "source": "images"}, "reads cached features, not images"),
    ):
        with pytest.raises(IgnavError, match=rf"datamodule\.in_view_probe: .*{message}"):
            _datamodule(tiny_data_dir, key, out, **kwargs)


@pytest.fixture(scope="module")
def overlap_probe_dir(tiny_data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("probe") / "overlap"
    manifest = fit(tiny_data_dir, out, epochs=1, hidden=16, progress=False, bit="goal_overlap")
    return out, manifest


def test_an_overlap_probe_is_fitted_on_overlap_bits_and_gives_only_that_input(
    overlap_probe_dir, probe_dir, tiny_data_dir, tmp_path, tiny_ckpt_dir
):
    from ignav.agent import Agent
    from ignav.data.goal_view import goal_in_view_frames, goal_overlap_frames
    from ignav.data.store import TrajectoryStore
    from ignav.eval.checkpoints import load_learned_module
    from ignav.sim.step_inputs import overlap_bit

    out, manifest = overlap_probe_dir
    store = TrajectoryStore.open(tiny_data_dir / "train.zarr")
    bits = overlap_bit(goal_overlap_frames(store))
    assert manifest["input"] == "goal_overlap"
    assert manifest["in_view_share"]["train"] == pytest.approx(bits.mean())
    assert bits.mean() != pytest.approx(goal_in_view_frames(store).mean())  # another label
    # Training frames of a goal_overlap policy take the probe's bits.
    key = manifest["encoder_key"]
    dm = _datamodule(tiny_data_dir, key, out, ["goal_overlap"])
    values = dm.dataset("train").step_inputs.numpy()
    np.testing.assert_array_equal(values[:, 0], _probe_says(out, key, tiny_data_dir))
    # A probe gives the one input it was fitted for: either way round is refused in one line.
    with pytest.raises(IgnavError, match=r"datamodule\.in_view_probe=.*: a probe of goal_overlap"):
        _datamodule(tiny_data_dir, key, out, ["goal_in_view"])
    overlap_policy = load_learned_module(tiny_ckpt_dir(["goal_overlap"]))
    in_view_policy = load_learned_module(tiny_ckpt_dir(["goal_in_view"]))
    assert Agent.from_config({"in_view_probe": str(out)}, overlap_policy).probe is not None
    for module, wrong, name in (
        (in_view_policy, out, "goal_overlap"),
        (overlap_policy, probe_dir[0], "goal_in_view"),
    ):
        with pytest.raises(IgnavError, match=rf"eval\.in_view_probe=.*: a probe of {name} gives"):
            Agent.from_config({"in_view_probe": str(wrong)}, module)
