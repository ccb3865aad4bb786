"""Episodes: labels on constructed cases, quota sampling, determinism, Habitat json.gz I/O and errors."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.episodes import (
    Episode,
    EpisodeConfig,
    difficulty_of,
    episode_to_dict,
    label,
    load_episodes,
    path_type_of,
    sample_episodes,
    save_episodes,
)
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import custom_scene
from ignav.task import DIFFICULTIES, PATH_TYPES

DEG = math.pi / 180
QUOTAS = {(p, d): 3 for p in PATH_TYPES for d in DIFFICULTIES}


@pytest.mark.parametrize(
    ("geo", "euc", "h0", "h1", "expect"),
    [
        (2.0, 1.9, 0.0, 0.0, "straight"),
        (2.0, 1.9, 0.0, 30 * DEG, "straight"),
        (2.0, 1.9, 330 * DEG, 0.0, "straight"),  # wraps around 0
        (2.0, 1.9, 0.0, 45 * DEG, "curved"),  # the heading threshold is strict
        (2.0, 1.9, 0.0, 60 * DEG, "curved"),
        (2.4, 2.0, 0.0, 0.0, "curved"),  # ratio 1.2 is not < 1.2
        (2.39, 2.0, 0.0, 0.0, "straight"),
        (6.0, 3.0, 0.0, 0.0, "curved"),
    ],
)
def test_path_type_labels(geo, euc, h0, h1, expect):
    assert path_type_of(geo, euc, h0, h1) == expect


@pytest.mark.parametrize(
    ("geo", "expect"),
    [
        (1.49, None),
        (1.5, "easy"),
        (2.99, "easy"),
        (3.0, "medium"),
        (4.99, "medium"),
        (5.0, "hard"),
        (9.99, "hard"),
        (10.0, None),
    ],
)
def test_difficulty_labels(geo, expect):
    assert difficulty_of(geo) == expect


def test_thresholds_configurable():
    cfg = EpisodeConfig(straight_ratio=1.5, straight_heading_deg=90.0)
    assert label(2.8, 2.0, 0.0, 60 * DEG, cfg) == ("straight", "easy")
    assert label(2.8, 2.0, 0.0, 60 * DEG) == ("curved", "easy")


def test_sampling_fills_quotas_with_consistent_labels(scene, nav):
    eps = sample_episodes(scene, nav, QUOTAS, seed=0)
    assert len(eps) == 18 and len({e.episode_id for e in eps}) == 18
    counts = {}
    for e in eps:
        counts[e.category] = counts.get(e.category, 0) + 1
        assert e.scene_id == scene.scene_id
        assert nav.is_free(*e.start_position) and nav.is_free(*e.goal_position)
        assert nav.component_at(*e.start_position) == nav.component_at(*e.goal_position)
        d = (
            NavGrid(scene).distance_field(e.goal_position).distance(*e.start_position)
        )  # fresh field
        assert d == e.geodesic_distance
        assert math.isclose(e.euclidean_distance, math.dist(e.start_position, e.goal_position))
        assert (
            label(e.geodesic_distance, e.euclidean_distance, e.start_heading, e.goal_heading)
            == e.category
        )
        for h in (e.start_heading, e.goal_heading):
            assert math.isclose(h / (math.pi / 6), round(h / (math.pi / 6)), abs_tol=1e-12)
    assert counts == QUOTAS


def test_sampling_is_deterministic(scene, nav):
    a = sample_episodes(scene, nav, QUOTAS, seed=5)
    assert a == sample_episodes(scene, NavGrid(scene), QUOTAS, seed=5)
    assert a != sample_episodes(scene, nav, QUOTAS, seed=6)


def test_impossible_quota_names_the_category():
    small = custom_scene(3.0, 3.0)
    nav = NavGrid(small)
    with pytest.raises(IgnavError, match=r"curved/hard: 0 of 2"):
        sample_episodes(small, nav, {("straight", "easy"): 1, ("curved", "hard"): 2}, seed=0)


@pytest.mark.parametrize(
    "quotas",
    [
        {("straight", "extreme"): 1},
        {("bendy", "easy"): 1},
        {"easy": 1},
        {("straight", "easy"): -1},
        {("straight", "easy"): 1.5},
    ],
)
def test_bad_quotas(scene, nav, quotas):
    with pytest.raises(IgnavError):
        sample_episodes(scene, nav, quotas, seed=0)


def test_json_gz_round_trip_is_exact(scene, nav, tmp_path):
    eps = sample_episodes(scene, nav, QUOTAS, seed=1)
    path = tmp_path / "val.json.gz"
    save_episodes(path, eps)
    assert load_episodes(path) == eps
    first = path.read_bytes()
    save_episodes(path, load_episodes(path))
    assert path.read_bytes() == first  # deterministic bytes
    assert [p.name for p in tmp_path.iterdir()] == ["val.json.gz"]  # no temp files left


def test_habitat_layout():
    ep = Episode(
        "e0", "gridhouse/3", (1.5, 2.25), math.pi / 2, (4.0, 1.0), 0.0, 3.5, 3.0, "curved", "medium"
    )
    d = episode_to_dict(ep)
    assert d["start_position"] == [1.5, 0.0, -2.25]
    # Facing +y in the plane is facing -z in Habitat: the identity rotation.
    assert np.allclose(d["start_rotation"], [0.0, 0.0, 0.0, 1.0])
    # Facing +x is a -90 degree turn about +y. Habitat's goals hold only position and radius: the
    # goal heading lives in info.
    assert d["goals"] == [{"position": [4.0, 0.0, -1.0], "radius": 1.0}]
    goal_rotation = d["info"].pop("goal_rotation")
    assert np.allclose(goal_rotation, [0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5)])
    assert d["info"] == {
        "geodesic_distance": 3.5,
        "euclidean_distance": 3.0,
        "path_type": "curved",
        "difficulty": "medium",
    }


def _write(path, data):
    with gzip.open(path, "wt") as f:
        json.dump(data, f)


def _good():
    ep = Episode(
        "e0", "gridhouse/3", (1.5, 2.25), math.pi / 2, (4.0, 1.0), 0.0, 3.5, 3.0, "curved", "medium"
    )
    return episode_to_dict(ep)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(scene_id="data/scene_datasets/mp3d/17DRP5sb8fy.glb"), "scene id"),
        (lambda d: d.pop("goals"), "goals"),
        (lambda d: d.update(goals=[]), "goals"),
        (lambda d: d.update(start_position=[1.0, 2.0]), "start_position"),
        (lambda d: d.update(start_rotation=[0.3, 0.0, 0.0, 0.95]), "vertical axis"),
        (lambda d: d.update(start_rotation=[0.0, math.sin(0.1), 0.0, math.cos(0.1)]), "30 degrees"),
        (lambda d: d["info"].update(difficulty="extreme"), "difficulty"),
        (lambda d: d["info"].pop("geodesic_distance"), "geodesic_distance"),
        (lambda d: d["info"].pop("goal_rotation"), "'goal_rotation'"),
        (lambda d: d["info"].update(goal_rotation=[0.0, 0.3, 0.0]), "info.goal_rotation"),
    ],
)
def test_malformed_episode_files(tmp_path, mutate, message):
    d = _good()
    mutate(d)
    path = tmp_path / "bad.json.gz"
    _write(path, {"episodes": [d]})
    with pytest.raises(IgnavError, match=message):
        load_episodes(path)


def test_not_an_episode_file(tmp_path):
    (tmp_path / "plain.json.gz").write_text("not gzip")
    with pytest.raises(IgnavError, match="gzip"):
        load_episodes(tmp_path / "plain.json.gz")
    _write(tmp_path / "noeps.json.gz", {"data": []})
    with pytest.raises(IgnavError, match="'episodes'"):
        load_episodes(tmp_path / "noeps.json.gz")
    with pytest.raises(IgnavError, match="does not exist"):
        load_episodes(tmp_path / "missing.json.gz")


def test_failed_save_leaves_old_file(tmp_path):
    path = tmp_path / "e.json.gz"
    _write(path, {"episodes": [_good()]})
    before = path.read_bytes()
    with pytest.raises(AttributeError):
        save_episodes(path, [object()])
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_episodes_identical_across_processes(scene, nav, tmp_path):
    import subprocess
    import sys

    code = (
        "import sys; from ignav.sim.scenes import make_scene; from ignav.sim.nav import NavGrid; "
        "from ignav.sim.episodes import sample_episodes, save_episodes; s = make_scene(1); "
        "q = {(p, d): 2 for p in ('straight', 'curved') for d in ('easy', 'medium', 'hard')}; "
        "save_episodes(sys.argv[1], sample_episodes(s, NavGrid(s), q, seed=4))"
    )
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "a.json.gz")], check=True)
    quotas = {(p, d): 2 for p in PATH_TYPES for d in DIFFICULTIES}
    save_episodes(tmp_path / "b.json.gz", sample_episodes(scene, nav, quotas, seed=4))
    assert (tmp_path / "a.json.gz").read_bytes() == (tmp_path / "b.json.gz").read_bytes()


OLD_FORMAT = Path(__file__).parent / "data" / "episodes_format0.json.gz"


def test_files_of_the_older_format_still_load(tmp_path):
    # Written by ignav before the goal heading moved to info (goals[0].rotation, as habitat-lab
    # refuses): same episodes, and saving them again writes the current format.
    with gzip.open(OLD_FORMAT, "rt") as f:
        raw = json.load(f)["episodes"]
    assert all("rotation" in d["goals"][0] and "goal_rotation" not in d["info"] for d in raw)
    old = load_episodes(OLD_FORMAT)
    assert [e.episode_id for e in old] == ["1-00000", "1-00001", "1-00002"]
    assert [round(e.goal_heading / (math.pi / 6)) for e in old] == [7, 5, 11]
    assert [e.category for e in old] == [
        ("straight", "easy"),
        ("curved", "medium"),
        ("curved", "hard"),
    ]
    save_episodes(tmp_path / "new.json.gz", old)
    assert load_episodes(tmp_path / "new.json.gz") == old
    with gzip.open(tmp_path / "new.json.gz", "rt") as f:
        new = json.load(f)["episodes"]
    for a, b in zip(raw, new, strict=True):
        assert b["info"]["goal_rotation"] == a["goals"][0].pop("rotation")
        assert a["goals"] == b["goals"]
    # A wrong old-format heading is reported under its old name.
    raw[0]["goals"][0]["rotation"] = [0.3, 0.0, 0.0, 0.95]
    _write(tmp_path / "bad.json.gz", {"episodes": raw})
    with pytest.raises(IgnavError, match=r"goals\[0\]\.rotation .* vertical axis"):
        load_episodes(tmp_path / "bad.json.gz")
