"""Per-frame goal distances from the scenes (the distance head's targets), their cache and batches."""

import numpy as np
import pytest

import ignav.data.distances as distances
from ignav.data.datamodule import TrajectoryDataModule
from ignav.data.store import TrajectoryStore
from ignav.data.windows import sequential_windows
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import custom_scene


def test_hand_checked_distances_around_a_wall(monkeypatch):
    # A wall from the bottom up to y = 3.0 at x = 2.0..2.2 (tests/sim/test_nav.py's detour room).
    nav = NavGrid(custom_scene(4.0, 4.0, walls=[(2.0, 0.1, 2.2, 3.0)]))
    monkeypatch.setattr("ignav.sim.env.load_scene", lambda scene_id, cfg=None: (None, nav))
    # Episode 0: goal (1, 1), frames at the goal and 1.5 m straight up from it (open floor).
    # Episode 1: goal (3.2, 1), a frame at (1, 1): round the wall's inflated top end.
    pos = np.array([[1.0, 1.0], [1.0, 2.5], [1.0, 1.0]], np.float32)
    goals = np.array([[1.0, 1.0], [3.2, 1.0]], np.float32)
    eps = {"frame_start": np.array([0, 2]), "num_steps": np.array([2, 1])}
    d = distances.compute_goal_distances(pos, goals, ["x", "x"], {}, eps)
    assert d.dtype == np.float32
    np.testing.assert_allclose(d[:2], [0.0, 1.5], atol=1e-5)
    detour = 2 * np.hypot(0.9, 2.1) + 0.4  # via the corners near (1.9, 3.1) and (2.3, 3.1)
    assert detour - 0.1 < d[2] < detour + 0.1


def test_smoke_store_distances_agree_with_the_episodes_and_are_cached(tiny_data_dir, tmp_path, monkeypatch):
    store = TrajectoryStore.open(tiny_data_dir / "val.zarr")
    d = distances.goal_distances(store, tmp_path)
    ep = store.episodes
    assert d.shape == (store.num_frames,) and np.isfinite(d).all()
    starts, steps = ep["frame_start"], ep["num_steps"]
    # The first frame is the start: its distance is the episode's geodesic distance.
    np.testing.assert_allclose(d[starts], ep["geodesic_distance"], rtol=1e-4, atol=1e-3)
    # The oracle ends within its stop radius (0.25 m); one 0.25 m step changes d by about that at
    # most (the grid field's interpolation allows a little more).
    assert (d[starts + steps - 1] <= 0.25 + 1e-4).all()
    for s, n in zip(starts, steps):
        assert (np.abs(np.diff(d[s : s + n])) <= 0.3).all()
    # A second call reads the cache (no scene is rebuilt); a changed store misses it.
    assert len(list(tmp_path.glob("goal_distance-*.npy"))) == 1
    monkeypatch.setattr(distances, "compute_goal_distances", lambda *a: pytest.fail("recomputed"))
    np.testing.assert_array_equal(distances.goal_distances(store, tmp_path), d)
    pos, goals, ids, sim = distances._inputs(store)
    key = distances.cache_key(pos, goals, ids, sim, ep)
    pos[0, 0] += 0.01
    assert distances.cache_key(pos, goals, ids, sim, ep) != key


def test_batches_carry_goal_distance_when_asked(tiny_data_dir, tmp_path):
    from ignav.models.encoder import build_encoder
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    from pathlib import Path

    with initialize_config_dir(config_dir=str(Path(__file__).parents[2] / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=["+experiment=smoke"])
    key = build_encoder(OmegaConf.to_container(cfg.encoder, resolve=True)).key
    dm = TrajectoryDataModule(str(tiny_data_dir), key, context_length=4, batch_size=3)
    dm.setup("validate")
    assert "goal_distance" not in next(iter(dm.val_dataloader()))  # off by default
    dm = TrajectoryDataModule(
        str(tiny_data_dir), key, context_length=4, batch_size=3, goal_distance=True,
        distance_cache_dir=str(tmp_path),
    )  # fmt: skip
    dm.setup("validate")
    ds = dm.datasets["val"]
    d = distances.goal_distances(TrajectoryStore.open(tiny_data_dir / "val.zarr"), tmp_path)
    batch = ds.__getitems__([tuple(k) for k in sequential_windows(ds.num_steps.numpy(), 4)[:3]])
    frame = ds.frame_start[batch["trajectory"]][:, None] + batch["start"][:, None] + np.arange(4)
    m = batch["mask"].numpy()
    np.testing.assert_allclose(batch["goal_distance"].numpy()[m], d[frame.numpy()[m]])
    assert (batch["goal_distance"].numpy()[~m] == 0).all()
