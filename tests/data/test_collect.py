"""Expert collection end to end on tiny scenes: quotas, exact replay, determinism, resume, shards."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf, open_dict

from collect_fixtures import collect_cfg as tiny_collect_cfg

from ignav.data import collection, expert
from ignav.data.store import EPISODE_COLUMNS, FRAME_FIELDS, GOAL_FIELDS, TrajectoryStore
from ignav.errors import IgnavError
from ignav.sim.episodes import load_episodes
from ignav.task import DIFFICULTIES, PATH_TYPES

SIZE = 48  # small frames keep the tests fast; the layout does not depend on the size


def collect_cfg(root: Path, *overrides: str):
    """The composed collect config: 2 tiny val scenes, one episode per category each."""
    return tiny_collect_cfg(root, "data.scenes.val.count=2", *overrides, image_size=SIZE)


def assert_same_store(a: Path, b: Path) -> None:
    sa, sb = TrajectoryStore.open(a), TrajectoryStore.open(b)
    assert (sa.num_frames, sa.num_episodes) == (sb.num_frames, sb.num_episodes)
    for name in EPISODE_COLUMNS:
        np.testing.assert_array_equal(sa.episodes[name], sb.episodes[name], err_msg=name)
    for name in FRAME_FIELDS:
        np.testing.assert_array_equal(
            sa.read_frames(name, 0, sa.num_frames), sb.read_frames(name, 0, sb.num_frames)
        )
    for name in GOAL_FIELDS:
        np.testing.assert_array_equal(
            sa.read_goals(name, slice(None)), sb.read_goals(name, slice(None))
        )
    drop = {"command"}
    assert {k: v for k, v in sa.attrs.items() if k not in drop} == {
        k: v for k, v in sb.attrs.items() if k not in drop
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One collection every test can compare against."""
    root = tmp_path_factory.mktemp("ref")
    return collection.collect_split(collect_cfg(root), "val")


def test_counts_match_quotas_and_outputs_exist(reference):
    store = TrajectoryStore.open(reference, image_size=SIZE)
    ep = store.episodes
    for p in PATH_TYPES:
        for d in DIFFICULTIES:
            assert ((ep["path_type"] == p) & (ep["difficulty"] == d)).sum() == 2  # 2 scenes x 1
    assert set(ep["scene_id"]) == {"gridhouse/100000", "gridhouse/100001"}
    assert ep["expert_success"].all() and (ep["expert_spl"] > 0.5).all()
    assert store.attrs["command"] == "python -m ignav.collect data=smoke split=val"
    actions = store.read_frames("action", 0, store.num_frames)
    ends = ep["frame_start"] + ep["num_steps"] - 1
    assert (actions[ends] == 0).all() and (np.delete(actions, ends) != 0).all()  # STOP ends each
    np.testing.assert_array_equal(actions, store.read_frames("expert_action", 0, store.num_frames))
    folder = reference.parent
    summary = json.loads((folder / "val_summary.json").read_text())
    assert summary["episodes"] == 12 and summary["categories"]["curved/hard"]["episodes"] == 2
    assert summary["categories"]["straight/easy"]["expert_attempted"] >= 2
    assert sum(summary["actions"].values()) == store.num_frames
    assert "| curved | hard | 2 |" in (folder / "val_summary.md").read_text()
    assert (folder / "val_summary.png").read_bytes()[:4] == b"\x89PNG"
    episodes = load_episodes(folder / "val.json.gz")
    assert [e.episode_id for e in episodes] == list(ep["episode_id"])
    assert not list(folder.glob(".*"))  # no temp or work folders left behind


def test_replay_reproduces_poses_and_images(reference):
    store = TrajectoryStore.open(reference)
    cfg = collect_cfg(Path("/unused"))
    env = expert.make_env(collection.job_spec(cfg, "val"))
    episodes = load_episodes(reference.with_suffix(".json.gz"))
    goal_rgb = store.read_goals("rgb", slice(None))
    for i, episode in enumerate(episodes):
        rec = store.read_episode(i, ("rgb", "action", "position", "heading", "collided", "reward"))
        obs, _ = env.reset(options={"episode": episode})
        np.testing.assert_array_equal(obs["goal_rgb"], goal_rgb[i])
        for t, action in enumerate(rec["action"]):
            state = env.state
            np.testing.assert_array_equal(obs["rgb"], rec["rgb"][t])
            np.testing.assert_array_equal(np.float32(state.position), rec["position"][t])
            assert np.float32(state.heading) == rec["heading"][t]
            obs, reward, terminated, _, info = env.step(int(action))
            assert info["collided"] == rec["collided"][t]
            assert np.float32(reward) == rec["reward"][t]
        assert terminated and info["success"]


def test_parallel_run_is_identical(reference, tmp_path):
    path = collection.collect_split(collect_cfg(tmp_path, "workers=2"), "val")
    assert_same_store(reference, path)
    a = (reference.with_suffix(".json.gz")).read_bytes()
    assert path.with_suffix(".json.gz").read_bytes() == a


def test_interrupted_run_resumes_to_the_same_store(reference, tmp_path, monkeypatch):
    cfg = collect_cfg(tmp_path)
    real = collection._scene_task
    calls = []

    def flaky(task):
        calls.append(task[1])
        if len(calls) == 2:
            raise KeyboardInterrupt  # stopped while the second scene was running
        return real(task)

    monkeypatch.setattr(collection, "_scene_task", flaky)
    with pytest.raises(KeyboardInterrupt):
        collection.collect_split(cfg, "val")
    out = Path(cfg.out)
    assert not out.exists()  # nothing half-written under the final name
    work = out.with_name(f".{out.name}.work")
    assert [p.name for p in work.glob("scene-*.npz")] == ["scene-100000.npz"]

    calls.clear()
    path = collection.collect_split(cfg, "val")
    assert calls == [100001]  # the finished scene was reused, not recollected
    assert_same_store(reference, path)
    assert not work.exists()


def test_rerun_of_a_complete_store_is_a_no_op(reference, tmp_path, monkeypatch):
    cfg = collect_cfg(tmp_path)
    path = collection.collect_split(cfg, "val")
    stamp = (path / "zarr.json").stat().st_mtime_ns
    monkeypatch.setattr(collection, "_scene_task", lambda task: pytest.fail("recollected"))
    assert collection.collect_split(cfg, "val") == path
    assert (path / "zarr.json").stat().st_mtime_ns == stamp
    # A changed spec is not "up to date": the store is rebuilt.
    monkeypatch.undo()
    collection.collect_split(collect_cfg(tmp_path, "data.seed=1"), "val")
    assert TrajectoryStore.open(path).attrs["seed"] == 1


def test_shards_open_as_the_whole_split(reference, tmp_path):
    for shard in (0, 1):
        out = collection.collect_split(collect_cfg(tmp_path, f"shard={shard}", "num_shards=2"), "val")
    assert sorted(p.name for p in out.glob("*.zarr")) == [
        "shard-00000-of-00002.zarr",
        "shard-00001-of-00002.zarr",
    ]
    sharded, single = TrajectoryStore.open(out), TrajectoryStore.open(reference)
    np.testing.assert_array_equal(sharded.episodes["episode_id"], single.episodes["episode_id"])
    np.testing.assert_array_equal(
        sharded.read_frames("rgb", 0, sharded.num_frames),
        single.read_frames("rgb", 0, single.num_frames),
    )
    assert json.loads(out.with_name("val_summary.json").read_text())["episodes"] == 12
    assert len(load_episodes(out.with_suffix(".json.gz"))) == 12


def test_noisy_expert_records_recoveries(tmp_path):
    path = collection.collect_split(collect_cfg(tmp_path, "data.expert.noise=0.3"), "val")
    store = TrajectoryStore.open(path)
    action = store.read_frames("action", 0, store.num_frames)
    expert = store.read_frames("expert_action", 0, store.num_frames)
    assert (action != expert).mean() > 0.1  # noise was injected ...
    assert store.episodes["expert_success"].all()  # ... and the expert still recovered
    assert store.attrs["expert"]["noise"] == 0.3


def test_called_from_another_app_config(tmp_path):
    # The training entry point passes a cfg without collect's own keys (out/split/workers).
    cfg = collect_cfg(tmp_path)
    plain = OmegaConf.create({k: OmegaConf.to_container(cfg[k]) for k in ("paths", "sim", "data")})
    with open_dict(plain):
        plain.progress, plain.workers = False, 1  # no out/split keys: the point of the test
    path = collection.collect_split(plain, "val")
    assert path == Path(cfg.data.dir) / "val.zarr" and TrajectoryStore.open(path).num_episodes == 12


def test_bad_requests_are_user_errors(tmp_path):
    with pytest.raises(IgnavError, match="split='dev'"):
        collection.collect_split(collect_cfg(tmp_path), "dev")
    with pytest.raises(IgnavError, match="shard=2 num_shards=2"):
        collection.collect_split(collect_cfg(tmp_path, "shard=2", "num_shards=2"), "val")
    with pytest.raises(IgnavError, match="noise"):
        collection.collect_split(collect_cfg(tmp_path, "data.expert.noise=2"), "val")


def test_impossible_quotas_name_the_config_keys(tmp_path):
    small = ("sim.scene.min_size=3", "sim.scene.max_size=3", "+sim.scene.min_rooms=1")
    cfg = collect_cfg(tmp_path, *small, "sim.scene.max_rooms=1")
    with pytest.raises(IgnavError, match=r"cannot fill episode quotas.*sim\.scene\.min_size"):
        collection.collect_split(cfg, "val")
