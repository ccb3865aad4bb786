"""Feature cache: values equal the encoder's, resume after interruption, refusal to mix encoders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

import ignav.data.features_cache as cache_mod
import ignav.data.featurize as features
from ignav.data.features_cache import feature_attrs, feature_keys, load_features
from ignav.data.store import TrajectoryStore, TrajectoryStoreWriter
from ignav.errors import IgnavError
from ignav.models.encoder import build_encoder
from ignav.training import feature_job

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def compose_features(tmp_path, *overrides):
    with initialize_config_dir(CONF, version_base="1.3"):
        return compose(
            "features",
            overrides=[
                "encoder=tiny",
                "encoder.dtype=fp32",
                f"paths.root_dir={tmp_path}",
                "data=smoke",
                "batch_size=16",
                *overrides,
            ],
        )


def make_store(path: Path, steps=(20, 31, 9), size: int = 128, seed: int = 0) -> Path:
    """A complete store of random images with the given episode lengths."""
    rng = np.random.default_rng(seed)
    e, n = len(steps), sum(steps)
    writer = TrajectoryStoreWriter(path, size, {"data_name": "smoke", "split": path.stem})
    writer.append(
        {
            "episode_id": [str(i) for i in range(e)],
            "scene_id": ["gridhouse/0"] * e,
            "path_type": ["straight"] * e,
            "difficulty": ["easy"] * e,
            "geodesic_distance": np.full(e, 2.0),
            "euclidean_distance": np.full(e, 2.0),
            "num_steps": list(steps),
            "expert_success": np.ones(e, bool),
            "expert_spl": np.ones(e),
            "expert_path_length": np.full(e, 2.0),
            "start_position": np.zeros((e, 2)),
            "start_heading": np.zeros(e),
        },
        {
            "rgb": rng.integers(0, 256, (n, size, size, 3), dtype=np.uint8),
            "action": np.ones(n),
            "expert_action": np.ones(n),
            "position": np.zeros((n, 2)),
            "heading": np.zeros(n),
            "collided": np.zeros(n, bool),
            "reward": np.zeros(n),
        },
        {
            "rgb": rng.integers(0, 256, (e, size, size, 3), dtype=np.uint8),
            "position": np.zeros((e, 2)),
            "heading": np.zeros(e),
        },
    )
    writer.finalize()
    return path


@pytest.fixture
def small_chunks(monkeypatch):
    # Several feature blocks per store, so resumption and prefetching are exercised.
    monkeypatch.setattr(cache_mod, "FEATURES_CHUNK", 16)
    monkeypatch.setattr(features, "FEATURES_CHUNK", 16)


def test_cached_features_equal_the_encoder(tmp_path, small_chunks):
    cfg = compose_features(tmp_path)
    path = make_store(tmp_path / "train.zarr")
    encoder = build_encoder(cfg.encoder)
    key = features.build_features(path, encoder, batch_size=7, progress=False)
    assert key == encoder.key
    store = TrajectoryStore.open(path)
    frames, goals = load_features(store, key)
    assert frames.shape == (60, encoder.dim) and goals.shape == (3, encoder.dim)
    assert frames.dtype == np.float16 and goals.dtype == np.float16
    expected = encoder(torch.from_numpy(store.read_frames("rgb", 25, 40))).numpy()
    np.testing.assert_array_equal(frames[25:40], expected.astype(np.float16))
    expected_goals = encoder(torch.from_numpy(store.read_goals("rgb", slice(None)))).numpy()
    np.testing.assert_array_equal(goals, expected_goals.astype(np.float16))
    attrs = feature_attrs(store, key)
    assert attrs["encoder"] == "tiny" and attrs["dim"] == encoder.dim
    assert attrs["recipe"] == {"blocks": 2, "cls": True, "pool": "grid2"}


def test_interrupted_job_resumes_to_the_same_features(tmp_path, small_chunks):
    cfg = compose_features(tmp_path)
    a = make_store(tmp_path / "a" / "train.zarr")
    b = make_store(tmp_path / "b" / "train.zarr")
    encoder = build_encoder(cfg.encoder)
    features.build_features(a, encoder, batch_size=16, progress=False)

    calls = {"n": 0}
    original = encoder.forward

    def flaky(images):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # as if the job were stopped mid-way
        return original(images)

    encoder.forward = flaky
    with pytest.raises(KeyboardInterrupt):
        features.build_features(b, encoder, batch_size=16, progress=False)
    attrs = TrajectoryStore.open(b).shards[0].root[f"features/{encoder.key}"].attrs
    assert attrs["frames_done"] == 32 and attrs["complete"] is False
    with pytest.raises(IgnavError, match="partial"):
        load_features(TrajectoryStore.open(b), encoder.key)

    calls["n"] = -100  # resume with a working encoder, counting only the remaining calls
    features.build_features(b, encoder, batch_size=16, progress=False)
    assert calls["n"] == -100 + 2 + 1  # frames 32..60 in two blocks, then one goal block
    fa, ga = load_features(TrajectoryStore.open(a), encoder.key)
    fb, gb = load_features(TrajectoryStore.open(b), encoder.key)
    np.testing.assert_array_equal(fa, fb)
    np.testing.assert_array_equal(ga, gb)


def test_a_failed_chunk_write_stops_the_job_and_keeps_the_chunks_before_it(
    tmp_path, small_chunks, monkeypatch
):
    # Chunks are written behind the encoder, in a second thread: a write error must still stop the
    # job (not be lost in the thread), leave the marker at the last chunk written, and resume.
    cfg = compose_features(tmp_path)
    path = make_store(tmp_path / "train.zarr")
    encoder = build_encoder(cfg.encoder)
    original = cache_mod.FeatureWriter.write
    calls = {"n": 0}

    def full_disk(self, name, start, values):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("No space left on device")
        return original(self, name, start, values)

    monkeypatch.setattr(cache_mod.FeatureWriter, "write", full_disk)
    with pytest.raises(OSError, match="No space"):
        features.build_features(path, encoder, batch_size=16, progress=False)
    attrs = TrajectoryStore.open(path).shards[0].root[f"features/{encoder.key}"].attrs
    assert attrs["frames_done"] == 16 and attrs["complete"] is False
    features.build_features(path, encoder, batch_size=16, progress=False)
    frames, _ = load_features(TrajectoryStore.open(path), encoder.key)
    expected = encoder(torch.from_numpy(TrajectoryStore.open(path).read_frames("rgb", 0, 60)))
    np.testing.assert_array_equal(frames, expected.numpy().astype(np.float16))


def test_refuses_to_mix_encoders_under_one_key(tmp_path, small_chunks):
    cfg = compose_features(tmp_path)
    path = make_store(tmp_path / "train.zarr")
    encoder = build_encoder(cfg.encoder)
    writer = cache_mod.FeatureWriter(path, encoder.key, encoder.dim, encoder.fingerprint)
    writer.write("frames", 0, np.zeros((16, encoder.dim)))
    # A partial cache under this key written by another build (e.g. edited weights directory).
    writer.group.attrs["fingerprint"] = '{"encoder": "something else"}'
    with pytest.raises(IgnavError, match=r"different encoder.*refusing to mix.*Delete"):
        features.build_features(path, encoder, progress=False)


def test_app_builds_every_split_and_reports_missing_stores(tmp_path, capsys):
    cfg = compose_features(tmp_path)
    data_dir = Path(cfg.data.dir)
    for split in ("train", "val"):
        make_store(data_dir / f"{split}.zarr", steps=(5, 6))
    with pytest.raises(IgnavError, match=r"no trajectory store.*collect data=smoke split=test"):
        feature_job(cfg)
    make_store(data_dir / "test.zarr", steps=(4,))
    keys = feature_job(cfg)
    assert len(set(keys)) == 1 and "cached in" in capsys.readouterr().out
    for split in ("train", "val", "test"):
        assert feature_keys(TrajectoryStore.open(data_dir / f"{split}.zarr")) == keys[:1]
    # A second run finds the cache complete and leaves it alone.
    assert feature_job(cfg) == keys


def test_prefetch_surfaces_reader_errors():
    def read(lo, hi):
        if lo >= 2:
            raise IgnavError("broken chunk")
        return np.arange(lo, hi)

    got = []
    with pytest.raises(IgnavError, match="broken chunk"):
        for _, block in features._prefetch(read, [(0, 2), (2, 4), (4, 6)]):
            got.append(block)
    np.testing.assert_array_equal(np.concatenate(got), [0, 1])


@pytest.mark.slow  # collects a store and times the encoder several times
def test_bench_reports_job_and_bare_throughput(monkeypatch):
    from ignav.bench import features as bench

    result = bench.run(quick=True)  # the quickstart's encoder: goal-fused, no retrieval figure
    assert result["images"] > 300 and result["encoder"].startswith("fused_cnn_gridhouse.")
    assert result["job_images_per_s"] > 0 and result["bare_images_per_s"] > 0
    assert result["ratio"] == pytest.approx(
        result["job_images_per_s"] / result["bare_images_per_s"]
    )
    assert result["serial_ratio"] == pytest.approx(
        1 / (1 + result["bare_images_per_s"] / result["read_images_per_s"])
    )
    assert result["place_retrieval_top1"] is None
    monkeypatch.setenv("IGNAV_BENCH_ENCODER", "encoder=tiny")
    result = bench.run(quick=True)
    assert result["encoder"].startswith("tiny.") and 0.5 < result["place_retrieval_top1"] <= 1.0


def test_a_goal_fused_read_gives_each_frame_its_goal_reading_goals_and_episode_ids_once(
    tmp_path, monkeypatch
):
    # 40 episodes of 3 frames: their goal images span two goal chunks (32 rows each).
    store = TrajectoryStore.open(make_store(tmp_path / "train.zarr", steps=(3,) * 40, size=32))
    real, ranges = store.read_goals, []

    def counted(field, indices):
        ranges.append(indices)
        return real(field, indices)

    real_frames, fields = store.read_frames, []

    def counted_frames(field, lo, hi):
        fields.append(field)
        return real_frames(field, lo, hi)

    monkeypatch.setattr(store, "read_goals", counted)
    monkeypatch.setattr(store, "read_frames", counted_frames)
    read = features._frames_reader(store, fused=True)
    pieces = [(lo, min(lo + 7, store.num_frames)) for lo in range(0, store.num_frames, 7)]
    for lo, hi in pieces:
        images, goals, goal_index = read(lo, hi)
        episode = real_frames("episode_index", lo, hi)
        np.testing.assert_array_equal(images, real_frames("rgb", lo, hi))
        np.testing.assert_array_equal(goals[goal_index], real("rgb", episode))
    assert ranges == [slice(0, 32), slice(32, 40)]  # one read per goal chunk, in order
    # the 120 frames sit in one feature chunk: their episode ids are read once, not per piece
    assert fields.count("episode_index") == 1 and fields.count("rgb") == len(pieces)
