"""The exploring expert on hand-built and seeded scenes: a sound map, no sight through walls, a goal
found behind a door, determinism, relabelling = executing, collisions, and bad settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.analysis.measure import rollout
from ignav.errors import IgnavError
from ignav.sim.agent import AgentState, heading_index, step_agent
from ignav.sim.episodes import sample_episodes
from ignav.sim.experts import EXPERT_KINDS, expert_spec, make_expert
from ignav.sim.explorer import EXPLORED, ExplorerConfig, ExplorerExpert, relabel
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import FREE, custom_scene
from ignav.sim.visibility import in_view
from ignav.task import MOVE_FORWARD, STOP

# Two rooms split by a wall at x = 3.0..3.1 m with a 1.1 m door at y = 3.0..4.1 m.
TWO_ROOMS = custom_scene(6.0, 4.0, walls=[(3.0, 0.1, 3.1, 3.0)], name="two-rooms")
TWO_NAV = NavGrid(TWO_ROOMS)
GOAL = (5.05, 1.05)  # off cell corners (sampled goals are nav-cell centres)


def _episode_in(scene, nav, category=("curved", "hard"), seed=0):
    return sample_episodes(scene, nav, {category: 1}, seed=seed)[0]


def _execute(scene, nav, ep, limit=350, **cfg):
    """(states, collided flags, actions) of the executing explorer."""
    ex = ExplorerExpert(scene, ep.goal_position, ep.goal_heading, ExplorerConfig(**cfg))
    state = AgentState(*ep.start_position, heading_index(ep.start_heading))
    states, flags, actions, collided = [], [], [], False
    for _ in range(limit):
        a = ex.next_action(state, collided)
        states.append(state)
        flags.append(collided)
        actions.append(a)
        if a == STOP:
            break
        state, collided = step_agent(nav, state, a)
    return states, flags, actions, ex


def test_no_sight_through_walls():
    # Facing the dividing wall from room A; the door is outside the field of view.
    ex = ExplorerExpert(TWO_ROOMS, GOAL, 0.0)
    ex.observe(AgentState(2.0, 1.5, 0))
    room_b = np.zeros_like(ex.seen, bool)
    room_b[:, 31:] = True  # x >= 3.1 m
    assert not (ex.seen[room_b] == EXPLORED).any()
    assert not ex.floor[room_b].any() and not ex.occ[room_b].any()
    assert ex.occ[10:25, 30].all()  # the wall face it looks at is mapped
    assert not ex.goal_seen and ex.goal is None


def test_finds_a_goal_behind_a_door():
    ep_start = AgentState(1.0, 1.0, 6)  # facing -x, away from the wall and the door
    assert not in_view(TWO_ROOMS, 1.0, 1.0, math.pi, *GOAL)
    ex = make_expert("explorer", TWO_ROOMS, TWO_NAV, GOAL, 0.0)
    state, collided, seen_at = ep_start, False, None
    for t in range(350):
        a = ex.next_action(state, collided)
        if ex.goal_seen and seen_at is None:
            seen_at = t
        if a == STOP:
            break
        state, collided = step_agent(TWO_NAV, state, a)
    assert a == STOP and seen_at is not None and seen_at > 0
    assert math.hypot(state.x - GOAL[0], state.y - GOAL[1]) <= 0.25 + 1e-9
    assert state.heading_index == 0  # turned to the goal heading before STOP
    assert state.y > 2.0 or state.x > 3.1  # it went round through the door side


def test_map_is_sound_on_a_generated_scene(scene, nav):
    ep = _episode_in(scene, nav)
    _, _, actions, ex = _execute(scene, nav, ep)
    assert actions[-1] == STOP
    truly_free = scene.kind == FREE
    occ = ex.occ.astype(bool)
    assert occ.sum() > 100
    # Obstacles it mapped are real (a couple of cells of tolerance for collision guesses).
    assert (occ & truly_free).sum() <= 2
    # Floor it saw is floor (where it stood is free by construction).
    assert not (ex.floor.astype(bool) & ~truly_free).any()
    # It knows only part of the scene: it explored, it was not handed the map.
    assert 0.05 < (ex.seen == EXPLORED).mean() < 0.95


def test_deterministic(scene, nav):
    ep = _episode_in(scene, nav, ("straight", "medium"), seed=3)
    a = _execute(scene, nav, ep)
    b = _execute(scene, nav, ep)
    assert a[2] == b[2] and a[0] == b[0]
    np.testing.assert_array_equal(a[3].occ, b[3].occ)


def test_relabelling_its_own_path_gives_its_own_actions(scene, nav):
    ep = _episode_in(scene, nav, ("curved", "medium"), seed=1)
    states, flags, actions, _ = _execute(scene, nav, ep)
    replay = ExplorerExpert(scene, ep.goal_position, ep.goal_heading)
    labels = []
    for s, c in zip(states, flags, strict=True):
        replay.observe(s, c)
        labels.append(replay.action())
        assert replay.action() == labels[-1]  # asking twice changes nothing
    assert labels == actions
    # The same from poses as a store keeps them (x, y, heading in radians).
    poses = [(s.x, s.y, s.heading) for s in states]
    assert relabel(scene, ep.goal_position, ep.goal_heading, poses, flags) == actions
    with pytest.raises(IgnavError, match="collided flags"):
        relabel(scene, ep.goal_position, ep.goal_heading, poses, flags[:-1])


def test_relabelling_another_path(scene, nav):
    # The oracle's path: the explorer's map grows along it, the goal comes into view, and at the
    # oracle's final pose (at the goal, facing its heading) the explorer's label is STOP too.
    ep = _episode_in(scene, nav, ("straight", "easy"), seed=2)
    oracle = make_expert("oracle", scene, nav, ep.goal_position, ep.goal_heading)
    state = AgentState(*ep.start_position, heading_index(ep.start_heading))
    ex = ExplorerExpert(scene, ep.goal_position, ep.goal_heading)
    known = []
    while True:
        a = oracle.next_action(state)
        ex.observe(state)
        known.append(int((ex.seen == EXPLORED).sum()))
        label = ex.action()
        if a == STOP:
            break
        state, _ = step_agent(nav, state, a)
    assert known == sorted(known) and known[-1] > known[0]
    assert ex.goal_seen and label == STOP


def test_a_collision_is_remembered():
    # A 5 cm step the camera cannot see from 0.3 m away: the planner walks into it once only.
    scene = custom_scene(4.0, 2.0, boxes=[(1.5, 0.1, 1.7, 2.1, 0.05)], name="low-step")
    nav = NavGrid(scene)
    ex = ExplorerExpert(scene, (3.0, 1.1), 0.0)
    start = AgentState(1.2, 1.1, 0)
    ex.observe(start)
    assert ex.goal_seen and ex.action() == MOVE_FORWARD
    new, collided = step_agent(nav, start, MOVE_FORWARD)
    assert collided and new == start
    ex.observe(new, collided=True)
    assert ex.occ[11, 14:18].any()  # the step in front is now on its map
    assert ex.action() != MOVE_FORWARD


def test_rollout_measures_like_the_env(scene, nav):
    ep = _episode_in(scene, nav, ("straight", "easy"), seed=4)
    ex = make_expert("explorer", scene, nav, ep.goal_position, ep.goal_heading)
    r = rollout(scene, nav, ep, ex, step_limit=100)
    assert r["success"] and r["final_distance"] <= 0.25 + 1e-6
    assert 0.0 < r["spl"] <= 1.0 and r["path_length"] >= 0.9 * r["geodesic"] - 0.25


def test_bad_settings_are_user_errors(scene, nav):
    for bad in (0.0, -1.0):
        with pytest.raises(IgnavError, match="view_range"):
            ExplorerConfig(view_range=bad)
        with pytest.raises(IgnavError, match="view_range"):
            expert_spec({"kind": "explorer", "explorer": {"view_range": bad}})
    with pytest.raises(IgnavError, match="start_weight"):
        ExplorerConfig(start_weight=-1.0)
    with pytest.raises(IgnavError, match="unknown expert 'teacher'"):
        make_expert("teacher", scene, nav, (1.0, 1.0), 0.0)
    with pytest.raises(IgnavError, match="unknown expert"):
        expert_spec({"kind": "Oracle"})
    with pytest.raises(IgnavError, match="unknown explorer setting"):
        expert_spec({"kind": "explorer", "explorer": {"range": 3.0}})
    with pytest.raises(IgnavError, match="before any observe"):
        ExplorerExpert(scene, (1.0, 1.0), 0.0).action()
    assert EXPERT_KINDS == ("oracle", "explorer")
    # The oracle's spec carries no explorer settings; the explorer's carries all of them.
    assert "explorer" not in expert_spec({"kind": "oracle", "explorer": {"view_range": 3.0}})
    full = expert_spec({"kind": "explorer", "explorer": {"view_range": 3.0}})["explorer"]
    assert full["view_range"] == 3.0 and "depth_size" in full and "stop_radius" not in full
    # The default trigger adds no key (stores collected before it existed keep their fingerprint).
    assert "trigger" not in full
    spec = expert_spec({"kind": "explorer", "explorer": {"trigger": "overlap"}})
    assert spec["explorer"]["trigger"] == "overlap"
    with pytest.raises(IgnavError, match=r"trigger='seen': choose one of \['in_view', 'overlap'\]"):
        expert_spec({"kind": "explorer", "explorer": {"trigger": "seen"}})


def test_measuring_command(capsys):
    from ignav.analysis.measure import main

    with pytest.raises(SystemExit) as err:
        main(["--experts", "explorer,teacher"])
    assert err.value.code == 2 and "error: unknown expert 'teacher'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:
        main(["--view-range", "0"])
    assert err.value.code == 2 and "view_range" in capsys.readouterr().err


def test_overlap_trigger_sees_the_goal_images_content_not_its_position():
    # Half a metre in front of the goal camera, facing it: the goal position is in view, but what
    # the goal image shows lies behind the agent. Just behind the goal, facing its heading, both are.
    ep = _episode_in(TWO_ROOMS, TWO_NAV, ("straight", "easy"))
    (gx, gy), gh = ep.goal_position, heading_index(ep.goal_heading)
    h = ep.goal_heading
    front = (gx + 0.5 * math.cos(h), gy + 0.5 * math.sin(h))
    behind = (gx - 0.3 * math.cos(h), gy - 0.3 * math.sin(h))
    assert TWO_NAV.is_free(*front) and TWO_NAV.is_free(*behind)
    poses = {
        "facing the goal": AgentState(*front, (gh + 6) % 12),
        "behind the goal": AgentState(*behind, gh),
    }
    expect = {"in_view": (True, True), "overlap": (False, True)}
    for trigger, seen in expect.items():
        for (name, pose), want in zip(poses.items(), seen):
            ex = ExplorerExpert(
                TWO_ROOMS, ep.goal_position, ep.goal_heading, ExplorerConfig(trigger=trigger)
            )
            ex.observe(pose)
            assert ex.goal_seen is want, (trigger, name)
    # Beyond view_range, content in view does not count.
    cfg = ExplorerConfig(trigger="overlap", view_range=0.01)
    far = ExplorerExpert(TWO_ROOMS, ep.goal_position, ep.goal_heading, cfg)
    far.observe(AgentState(*front, gh))
    assert not far.goal_seen
    # The overlap explorer still finds a goal behind the door.
    actions = _execute(TWO_ROOMS, TWO_NAV, _episode_in(TWO_ROOMS, TWO_NAV), trigger="overlap")[2]
    assert actions[-1] == STOP
