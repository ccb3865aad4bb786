"""`data.expert.kind`: collecting with the exploring expert, and bad expert settings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collect_fixtures import collect_cfg

import ignav.data.collection as collect
from ignav.data.store import TrajectoryStore
from ignav.errors import IgnavError



def _cfg(root: Path, *overrides: str):
    return collect_cfg(root, "data.scenes.val.count=1", *overrides)


def test_explorer_trajectories_are_recorded_and_fingerprinted(tmp_path):
    path = collect.collect_split(_cfg(tmp_path, "data.expert.kind=explorer"), "val")
    store = TrajectoryStore.open(path)
    expert = store.attrs["expert"]
    assert expert["kind"] == "explorer" and expert["explorer"]["view_range"] == 4.0
    assert store.num_episodes == 6 and store.episodes["expert_success"].all()
    actions = store.read_frames("action", 0, store.num_frames)
    labels = store.read_frames("expert_action", 0, store.num_frames)
    np.testing.assert_array_equal(actions, labels)
    # The oracle's spec of the same split carries no explorer settings and another fingerprint.
    oracle = collect.job_spec(_cfg(tmp_path), "val")
    assert oracle["expert"]["kind"] == "oracle" and "explorer" not in oracle["expert"]
    assert collect.fingerprint_of(oracle) != store.attrs["fingerprint"]
    # Another view range is another dataset.
    spec = collect.job_spec(_cfg(tmp_path, "data.expert.kind=explorer"), "val")
    spec3 = collect.job_spec(
        _cfg(tmp_path, "data.expert.kind=explorer", "data.expert.explorer.view_range=3"), "val"
    )
    assert collect.fingerprint_of(spec) != collect.fingerprint_of(spec3)


def test_bad_expert_settings_are_user_errors(tmp_path):
    with pytest.raises(IgnavError, match="unknown expert 'teacher'"):
        collect.collect_split(_cfg(tmp_path, "data.expert.kind=teacher"), "val")
    for bad in ("0", "-2"):
        cfg = _cfg(tmp_path, "data.expert.kind=explorer", f"data.expert.explorer.view_range={bad}")
        with pytest.raises(IgnavError, match="view_range"):
            collect.collect_split(cfg, "val")
    assert not list(tmp_path.rglob("*.zarr"))  # nothing written


def test_region_stop_labels_are_recorded_and_fingerprinted(tmp_path):
    from ignav.data.distances import goal_distances
    from ignav.sim.experts import StopRegion, in_stop_region

    region_cfg = _cfg(tmp_path / "r", "data.expert.stop_region.kind=region")
    store = TrajectoryStore.open(collect.collect_split(region_cfg, "val"))
    assert store.attrs["expert"]["stop_region"] == {"kind": "region", "radius": 0.75, "angle_deg": 30.0}
    pose_spec = collect.job_spec(_cfg(tmp_path / "p"), "val")
    assert "stop_region" not in pose_spec["expert"]
    region_spec = collect.job_spec(region_cfg, "val")
    assert collect.fingerprint_of(region_spec) != collect.fingerprint_of(pose_spec)
    ep = store.episodes
    labels = store.read_frames("expert_action", 0, store.num_frames)
    heading = store.read_frames("heading", 0, store.num_frames)
    goal_heading = store.read_goals("heading", slice(None))
    d = goal_distances(store)
    last = ep["frame_start"] + ep["num_steps"] - 1
    # STOP exactly once per episode, at its end, in the region; never inside it before.
    assert (labels[last] == 0).all() and (labels == 0).sum() == store.num_episodes
    region = StopRegion(0.75, 30.0)
    for e, (s, n) in enumerate(zip(ep["frame_start"], ep["num_steps"])):
        inside = [in_stop_region(d[f], heading[f], goal_heading[e], region) for f in range(s, s + n)]
        assert inside[-1] and not any(inside[:-1])
    assert store.episodes["expert_success"].all()
