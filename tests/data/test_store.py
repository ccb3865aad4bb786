"""Trajectory store: round trip, shard folders, and refusal of bad stores with the fixing command."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import zarr

from ignav.data.features_cache import FeatureWriter, feature_keys, load_features
from ignav.data.store import (
    TrajectoryStore,
    TrajectoryStoreWriter,
    shard_name,
    store_paths,
)
from ignav.errors import IgnavError

SIZE = 16


def fake_batch(rng: np.random.Generator, steps: list[int], scene: int = 0):
    """Random episode columns, frames and goals for episodes of the given lengths."""
    e, n = len(steps), sum(steps)
    episodes = {
        "episode_id": [f"{scene}-{i}" for i in range(e)],
        "scene_id": [f"gridhouse/{scene}"] * e,
        "path_type": rng.choice(["straight", "curved"], e),
        "difficulty": rng.choice(["easy", "medium", "hard"], e),
        "geodesic_distance": rng.uniform(1.5, 10, e),
        "euclidean_distance": rng.uniform(1.5, 10, e),
        "num_steps": steps,
        "expert_success": np.ones(e, bool),
        "expert_spl": rng.uniform(0, 1, e),
        "expert_path_length": rng.uniform(1.5, 10, e),
        "start_position": rng.normal(size=(e, 2)),
        "start_heading": rng.uniform(-3, 3, e),
    }
    frames = {
        "rgb": rng.integers(0, 256, (n, SIZE, SIZE, 3), dtype=np.uint8),
        "action": rng.integers(0, 4, n),
        "expert_action": rng.integers(0, 4, n),
        "position": rng.normal(size=(n, 2)),
        "heading": rng.uniform(-3, 3, n),
        "collided": rng.random(n) < 0.1,
        "reward": rng.normal(size=n),
    }
    goals = {
        "rgb": rng.integers(0, 256, (e, SIZE, SIZE, 3), dtype=np.uint8),
        "position": rng.normal(size=(e, 2)),
        "heading": rng.uniform(-3, 3, e),
    }
    return episodes, frames, goals


def write_store(path, batches, attrs=None):
    """Write the batches to a complete store at `path`."""
    writer = TrajectoryStoreWriter(
        path, SIZE, {"data_name": "quickstart", "split": "train", **(attrs or {})}
    )
    for batch in batches:
        writer.append(*batch)
    writer.finalize()
    return path


@pytest.fixture
def batches():
    rng = np.random.default_rng(0)
    return [fake_batch(rng, [5, 40, 7], scene=0), fake_batch(rng, [33, 3], scene=1)]


@pytest.fixture
def store_path(tmp_path, batches):
    return write_store(tmp_path / "train.zarr", batches)


def test_round_trip(store_path, batches):
    store = TrajectoryStore.open(store_path, image_size=SIZE)
    assert (store.num_episodes, store.num_frames, store.image_size) == (5, 88, SIZE)
    ep = store.episodes
    assert ep["episode_id"].dtype.kind == "U" and ep["path_type"].dtype.kind == "U"
    assert list(ep["episode_id"]) == ["0-0", "0-1", "0-2", "1-0", "1-1"]
    np.testing.assert_array_equal(ep["frame_start"], [0, 5, 45, 52, 85])
    np.testing.assert_array_equal(ep["num_steps"], [5, 40, 7, 33, 3])
    rgb = np.concatenate([b[1]["rgb"] for b in batches])
    # A range that crosses rgb chunk (32-frame) boundaries and the two appended batches.
    np.testing.assert_array_equal(store.read_frames("rgb", 30, 70), rgb[30:70])
    pos = np.concatenate([b[1]["position"] for b in batches]).astype(np.float32)
    np.testing.assert_array_equal(store.read_frames("position", 0, 88), pos)
    idx = store.read_frames("episode_index", 0, 88)
    np.testing.assert_array_equal(idx, np.repeat(np.arange(5), [5, 40, 7, 33, 3]))
    goals = np.concatenate([b[2]["rgb"] for b in batches])
    np.testing.assert_array_equal(store.read_goals("rgb", [4, 0, 2]), goals[[4, 0, 2]])
    np.testing.assert_array_equal(store.read_goals("rgb", slice(1, 3)), goals[1:3])
    at = np.array([70, 3, 3, 87, 31, 32])  # any order, repeats, across chunks and batches
    np.testing.assert_array_equal(store.read_frames_at("rgb", at), rgb[at])
    np.testing.assert_array_equal(store.read_frames_at("episode_index", at), [3, 0, 0, 4, 1, 1])
    episode = store.read_episode(3, ("action", "rgb"))
    np.testing.assert_array_equal(episode["rgb"], rgb[52:85])
    assert store.read_frames("collided", 0, 88).dtype == np.bool_


def test_shard_folder_reads_as_one_dataset(tmp_path, batches, store_path):
    folder = tmp_path / "sharded.zarr"
    for i, batch in enumerate(batches):
        write_store(folder / shard_name(i, 2), [batch], {"shard": {"index": i, "count": 2}})
    sharded = TrajectoryStore.open(folder)
    single = TrajectoryStore.open(store_path)
    assert sharded.num_frames == single.num_frames and sharded.num_episodes == 5
    for name in ("frame_start", "episode_id", "difficulty"):
        np.testing.assert_array_equal(sharded.episodes[name], single.episodes[name])
    for field in ("rgb", "episode_index", "action"):
        np.testing.assert_array_equal(
            sharded.read_frames(field, 40, 60), single.read_frames(field, 40, 60)
        )
    np.testing.assert_array_equal(
        sharded.read_goals("rgb", [4, 1]), single.read_goals("rgb", [4, 1])
    )
    at = [80, 2, 45, 60]
    for field in ("rgb", "episode_index"):
        np.testing.assert_array_equal(
            sharded.read_frames_at(field, at), single.read_frames_at(field, at)
        )
    assert len(store_paths(folder)) == 2


def test_missing_shard_names_the_command(tmp_path, batches):
    folder = tmp_path / "train.zarr"
    write_store(folder / shard_name(1, 3), [batches[0]], {"shard": {"index": 1, "count": 3}})
    with pytest.raises(IgnavError, match=r"missing \[0, 2\].*shard=0 num_shards=3"):
        TrajectoryStore.open(folder)


def test_missing_path(tmp_path):
    with pytest.raises(IgnavError, match=r"python -m ignav.collect data=quickstart split=val"):
        TrajectoryStore.open(tmp_path / "quickstart" / "val.zarr")


def test_incomplete_store(tmp_path, batches):
    path = tmp_path / "train.zarr"
    writer = TrajectoryStoreWriter(path, SIZE, {"data_name": "quickstart", "split": "train"})
    writer.append(*batches[0])  # no finalize: as if interrupted
    with pytest.raises(IgnavError, match=r"incomplete.*python -m ignav.collect"):
        TrajectoryStore.open(path)


def test_wrong_version(store_path):
    zarr.open_group(str(store_path), mode="r+").attrs["version"] = 99
    with pytest.raises(IgnavError, match=r"version 99.*reads version 1.*rebuild"):
        TrajectoryStore.open(store_path)


def test_wrong_image_size(store_path):
    with pytest.raises(IgnavError, match=r"16x16 images but 128x128.*data.image_size=16"):
        TrajectoryStore.open(store_path, image_size=128)


def test_not_a_store(tmp_path):
    (tmp_path / "train.zarr").mkdir()
    (tmp_path / "train.zarr" / "notes.txt").write_text("x")
    with pytest.raises(IgnavError, match="neither a trajectory store"):
        TrajectoryStore.open(tmp_path / "train.zarr")


def test_missing_chunk_is_truncation(store_path):
    chunk = next((store_path / "frames" / "rgb" / "c").iterdir())
    shutil.rmtree(chunk) if chunk.is_dir() else chunk.unlink()
    with pytest.raises(IgnavError, match=r"truncated: frames/rgb has \d+ of 3 chunks"):
        TrajectoryStore.open(store_path)


def test_missing_array_is_truncation(store_path):
    shutil.rmtree(store_path / "frames" / "reward")
    with pytest.raises(IgnavError, match="truncated: frames/reward is missing"):
        TrajectoryStore.open(store_path)


def test_damaged_chunk_is_corruption(store_path):
    chunk = store_path / "frames" / "rgb" / "c" / "1" / "0" / "0" / "0"
    chunk.write_bytes(chunk.read_bytes()[:100])
    store = TrajectoryStore.open(store_path)
    with pytest.raises(IgnavError, match=r"corrupted: reading frames/rgb failed.*rebuild"):
        store.read_frames("rgb", 32, 40)


def test_features_round_trip_and_refusals(store_path):
    store = TrajectoryStore.open(store_path)
    key = "tiny.rand-s0.cls2-grid2.fp32.abcd1234"
    with pytest.raises(
        IgnavError, match=r"python -m ignav.features data=quickstart split=train encoder=tiny"
    ):
        load_features(store, key)
    writer = FeatureWriter(store_path, key, 6, {"encoder": "tiny", "recipe": "a"})
    frames = np.random.default_rng(1).normal(size=(88, 6))
    writer.write("frames", 0, frames[:50])
    with pytest.raises(IgnavError, match=r"partial.*50/88.*rerun"):
        load_features(store, key)
    # Resuming with the same encoder continues from the progress marker.
    writer = FeatureWriter(store_path, key, 6, {"encoder": "tiny", "recipe": "a"})
    assert writer.done("frames") == 50
    writer.write("frames", 50, frames[50:])
    writer.write("goals", 0, np.ones((5, 6)))
    writer.finalize()
    f, g = load_features(TrajectoryStore.open(store_path), key)
    assert f.dtype == np.float16 and f.shape == (88, 6) and g.shape == (5, 6)
    np.testing.assert_allclose(f, frames.astype(np.float16))
    assert feature_keys(TrajectoryStore.open(store_path)) == [key]
    with pytest.raises(IgnavError, match=r"different encoder.*refusing to mix"):
        FeatureWriter(store_path, key, 6, {"encoder": "tiny", "recipe": "b"})


def test_writer_rejects_inconsistent_batches(tmp_path, batches):
    writer = TrajectoryStoreWriter(tmp_path / "x.zarr", SIZE)
    episodes, frames, goals = batches[0]
    frames = {**frames, "action": frames["action"][:-1]}
    with pytest.raises(ValueError, match="frames/action: shape"):
        writer.append(episodes, frames, goals)
