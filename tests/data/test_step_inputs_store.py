"""Extra per-step inputs in training batches equal what a rollout computes from the env state."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ignav.data.datamodule import TrajectoryDataModule
from ignav.data.store import TrajectoryStore
from ignav.errors import IgnavError
from ignav.eval.rollout import make_env_factory
from ignav.sim.episodes import load_episodes
from ignav.sim.step_inputs import env_step_inputs

NAMES = [
    "goal_pose",
    "collided",
    "goal_pose_in_view",
    "goal_bearing_in_view",
    "goal_in_view",
    "goal_overlap",
]


def test_batches_carry_the_inputs_a_replay_of_the_episode_computes(tiny_data_dir):
    store = TrajectoryStore.open(tiny_data_dir / "test.zarr")
    key = _feature_key(store)
    dm = TrajectoryDataModule(str(tiny_data_dir), key, context_length=64, batch_size=2, inputs=NAMES)
    dm.setup("test")
    batch = next(iter(dm.test_dataloader()))
    assert batch["step_inputs"].shape == (2, 64, 21)
    assert (batch["step_inputs"][~batch["mask"]] == 0).all()
    episodes = {e.episode_id: e for e in load_episodes(tiny_data_dir / "test.json.gz")}
    env = make_env_factory(store.attrs["sim"])()
    actions = store.read_frames("action", 0, store.num_frames)
    collided = store.read_frames("collided", 0, store.num_frames)
    in_view, overlap = [], []
    for row in range(2):
        traj = int(batch["trajectory"][row])
        ep = episodes[str(store.episodes["episode_id"][traj])]
        start, n = int(store.episodes["frame_start"][traj]), int(store.episodes["num_steps"][traj])
        env.reset(options={"episode": ep})
        for t in range(n):
            got = batch["step_inputs"][row, t].numpy()
            # The store keeps poses as float32: the bearing of a goal a centimetre away moves by
            # ~1e-5 rad with that rounding.
            np.testing.assert_allclose(got, env_step_inputs(NAMES, env), atol=1e-3)
            assert got[7] == (float(collided[start + t - 1]) if t else 0.0)
            in_view.append(got[15])
            overlap.append(got[20])
            env.step(int(actions[start + t]))
    assert 0 < np.mean(in_view) < 1  # both cases of the in-view input were compared
    assert 0 < np.mean(overlap) < 1  # and of the overlap input


def _feature_key(store) -> str:
    from ignav.data.features_cache import feature_keys

    return feature_keys(store)[0]


def test_unknown_input_is_refused_before_loading(tiny_data_dir):
    with pytest.raises(IgnavError, match="unknown input 'gps'"):
        TrajectoryDataModule(str(tiny_data_dir), "k", inputs=["gps"])


def test_no_inputs_no_step_inputs_key(tiny_data_dir):
    store = TrajectoryStore.open(tiny_data_dir / "test.zarr")
    dm = TrajectoryDataModule(str(tiny_data_dir), _feature_key(store), batch_size=2)
    dm.setup("test")
    assert "step_inputs" not in next(iter(dm.test_dataloader()))
    assert torch.is_tensor(next(iter(dm.test_dataloader()))["obs"])


def test_bearing_noise_turns_each_frames_goal_pose_by_a_fixed_draw(tiny_data_dir):
    store = TrajectoryStore.open(tiny_data_dir / "test.zarr")
    key, names = _feature_key(store), ["goal_pose_in_view"]

    def inputs(noise):
        dm = TrajectoryDataModule(str(tiny_data_dir), key, inputs=names, bearing_noise_deg=noise)
        return dm.dataset("test").step_inputs.numpy()

    exact, noisy = inputs(0.0), inputs(20.0)
    assert np.array_equal(noisy, inputs(20.0))  # one fixed draw per frame, from seed and split
    seen = exact[:, 7] == 1
    assert seen.any() and (~seen).any()
    assert (noisy[~seen] == 0).all() and (noisy[:, 7] == exact[:, 7]).all()
    np.testing.assert_allclose(noisy[:, 2], exact[:, 2], atol=1e-6)  # distance stays
    np.testing.assert_allclose(noisy[:, 5:7], exact[:, 5:7], atol=1e-6)  # goal heading stays
    turn = np.arctan2(noisy[seen, 4], noisy[seen, 3]) - np.arctan2(exact[seen, 4], exact[seen, 3])
    turn = np.degrees(np.angle(np.exp(1j * turn)))
    assert 10 < turn.std() < 30 and len(np.unique(np.round(turn, 3))) > len(turn) // 2
    with pytest.raises(IgnavError, match=r"datamodule\.bearing_noise_deg=20.*model\.inputs"):
        TrajectoryDataModule(str(tiny_data_dir), key, inputs=["collided"], bearing_noise_deg=20)
