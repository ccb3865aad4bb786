"""Episodes are checked against the scene they name: free, connected, at the recorded geodesic."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from ignav.errors import IgnavError
from ignav.sim.check import check_episodes, episode_problem
from ignav.sim.episodes import load_episodes, save_episodes
from ignav.sim.scenes import SceneConfig

EPISODES = Path(__file__).parent / "data" / "episodes_format0.json.gz"  # 3 episodes of gridhouse/1


@pytest.fixture(scope="module")
def episodes():
    return load_episodes(EPISODES)


def test_episodes_of_their_own_scene_pass(episodes):
    assert check_episodes(episodes) == episodes
    assert check_episodes(episodes, {"width": 64, "scene": None}) == episodes
    assert all(episode_problem(e) is None for e in episodes)


def test_episodes_naming_a_scene_of_other_data_are_refused(episodes, tmp_path):
    # The case: a file whose scene_id is gridhouse/987654, not the scene it was sampled in.
    moved = [dataclasses.replace(e, scene_id="gridhouse/987654") for e in episodes]
    save_episodes(tmp_path / "other.json.gz", moved)
    with pytest.raises(
        IgnavError, match=r"^episode '1-00000' does not fit its scene gridhouse/987654: its "
    ) as info:
        check_episodes(load_episodes(tmp_path / "other.json.gz"))
    assert "python -m ignav.collect" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"geodesic_distance": 4.5},
            r"its recorded geodesic distance is 4\.50 m but the scene's is 2\.67 m",
        ),
        ({"start_position": (0.02, 0.02)}, r"its start \(0\.02, 0\.02\) is not free space"),
        ({"goal_position": (0.02, 0.02)}, "its goal .* is not free space"),
    ],
)
def test_the_first_bad_episode_is_named(episodes, change, message):
    bad = [episodes[0], dataclasses.replace(episodes[1], episode_id="x-1", **change), episodes[2]]
    bad[0] = dataclasses.replace(bad[0], **change, episode_id="x-0")
    with pytest.raises(
        IgnavError, match=rf"^episode 'x-0' does not fit its scene gridhouse/1: {message}"
    ):
        check_episodes(bad)


def test_other_scene_settings_are_refused(episodes):
    # The same ids regenerate other scenes under other `sim.scene` settings.
    small = {"scene": {"min_size": 6.0, "max_size": 7.0, "max_rooms": 3}}
    with pytest.raises(IgnavError, match="does not fit its scene gridhouse/1"):
        check_episodes(episodes, small)
    with pytest.raises(IgnavError, match="does not fit"):
        check_episodes(episodes, SceneConfig(min_size=6.0, max_size=7.0, max_rooms=3))


def test_evaluation_loading_checks_the_episodes(episodes, tmp_path):
    from ignav.eval.online import load_eval_episodes

    assert load_eval_episodes(EPISODES) == episodes
    moved = [dataclasses.replace(e, scene_id="gridhouse/987654") for e in episodes]
    save_episodes(tmp_path / "other.json.gz", moved)
    with pytest.raises(IgnavError, match="does not fit its scene gridhouse/987654"):
        load_eval_episodes(tmp_path / "other.json.gz", sim={"success_distance": 1.0})
