"""Navigation: geodesic vs euclidean, hand-computed detours, unreachable goals, the expert."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.agent import AgentState, heading_index, move_blocked, step_agent
from ignav.sim.episodes import sample_episodes
from ignav.sim.nav import NavGrid, ShortestPathFollower
from ignav.sim.scenes import custom_scene, make_scene
from ignav.task import DIFFICULTIES, PATH_TYPES, STOP

EMPTY = NavGrid(custom_scene(4.0, 3.0))
# A wall from the bottom up to y = 3.0 at x = 2.0..2.2; the only way round is over its top end.
DETOUR = NavGrid(custom_scene(4.0, 4.0, walls=[(2.0, 0.1, 2.2, 3.0)]))
# A wall from floor to ceiling across the room: two components.
SPLIT = NavGrid(custom_scene(4.0, 3.0, walls=[(2.0, 0.0, 2.1, 3.2)]))


def _free_points(nav, n, seed=0):
    rng = np.random.default_rng(seed)
    ij = np.argwhere(nav.labels == nav.largest_component)
    pick = ij[rng.choice(len(ij), n, replace=False)]
    return np.stack([(pick[:, 1] + 0.5) * nav.cell, (pick[:, 0] + 0.5) * nav.cell], 1)


def test_geodesic_equals_euclidean_in_empty_room():
    pts = _free_points(EMPTY, 40)
    for g in pts[:8]:
        field = EMPTY.distance_field(tuple(g))
        d = field.distances(pts)
        e = np.hypot(pts[:, 0] - g[0], pts[:, 1] - g[1])
        assert np.allclose(d, e, atol=1e-9)
    # Off-centre query points too (agents are rarely on cell centres).
    field = EMPTY.distance_field((1.0, 1.0))
    assert math.isclose(field.distance(3.3, 2.7), math.hypot(2.3, 1.7), abs_tol=1e-9)
    assert field.distance(1.0, 1.0) == 0.0


def test_geodesic_at_least_euclidean(scene, nav):
    pts = _free_points(nav, 300, seed=1)
    for g in pts[:5]:
        d = nav.distance_field(tuple(g)).distances(pts)
        e = np.hypot(pts[:, 0] - g[0], pts[:, 1] - g[1])
        ok = np.isfinite(d)
        assert ok.mean() > 0.95
        assert np.all(d[ok] >= e[ok] - 1e-9)
        assert (d[ok] > e[ok] * 1.05).any()  # walls really make detours


def test_hand_computed_detour():
    # Inflated wall corner at about (1.9, 3.1) and (2.3, 3.1): (1,1) -> corners -> (3.2, 1).
    expect = 2 * math.hypot(0.9, 2.1) + 0.4
    d = DETOUR.geodesic_distance((1.0, 1.0), (3.2, 1.0))
    assert expect - 0.1 < d < expect + 0.1
    path = DETOUR.shortest_path((1.0, 1.0), DETOUR.distance_field((3.2, 1.0)))
    assert path[0] == (1.0, 1.0) and path[-1] == (3.2, 1.0)
    assert max(p[1] for p in path) > 3.0  # goes over the wall's end
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
    assert math.isclose(length, d, rel_tol=1e-6)


def test_shortest_path_segments_are_collision_free(scene, nav):
    pts = _free_points(nav, 20, seed=3)
    field = nav.distance_field(tuple(pts[0]))
    for p in pts[1:]:
        path = nav.shortest_path(tuple(p), field)
        for a, b in itertools.pairwise(path):
            # Inflated grid cells vs the exact disc: allow a few mm of rounding.
            assert not move_blocked(scene.occupied, scene.cell, a[0], a[1], b[0], b[1], 0.09)


def test_unreachable_is_infinite():
    assert len(SPLIT.component_sizes) == 2
    field = SPLIT.distance_field((1.0, 1.5))
    assert field.distance(3.0, 1.5) == math.inf
    assert math.isfinite(field.distance(1.5, 2.0))
    assert SPLIT.shortest_path((3.0, 1.5), field) == []
    assert SPLIT.component_at(1.0, 1.5) != SPLIT.component_at(3.0, 1.5)
    # A goal inside a wall: nothing can reach it.
    assert SPLIT.distance_field((2.05, 1.5)).distance(1.0, 1.5) == math.inf


def test_free_matches_dynamics(scene, nav):
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = scene.bounds
    for x, y in rng.uniform([xmin, ymin], [xmax, ymax], (500, 2)):
        i, j = nav.cell_of(x, y)
        cx, cy = nav.cell_center(i, j)
        assert nav.free[i, j] == nav.is_free(cx, cy)


def test_bad_nav_args(scene):
    with pytest.raises(IgnavError):
        NavGrid(scene, cell=0.0)
    with pytest.raises(IgnavError):
        NavGrid(scene, agent_radius=-1.0)


def _run_expert(nav, ep, limit=400):
    follower = ShortestPathFollower(nav, ep.goal_position, ep.goal_heading)
    s = AgentState(*ep.start_position, heading_index(ep.start_heading))
    actions = []
    for _ in range(limit):
        a = follower.next_action(s)
        actions.append(a)
        if a == STOP:
            break
        s, _ = step_agent(nav, s, a)
    return s, actions, follower.field.distance(s.x, s.y)


def _expert_rate(seeds, per_category):
    results = []
    for seed in seeds:
        scene = make_scene(seed)
        nav = NavGrid(scene)
        quotas = {(p, d): per_category for p in PATH_TYPES for d in DIFFICULTIES}
        for ep in sample_episodes(scene, nav, quotas, seed=seed):
            s, actions, d = _run_expert(nav, ep)
            ok = actions[-1] == STOP and d < 1.0
            results.append((ok, d, s.heading_index == heading_index(ep.goal_heading)))
    return results


def test_expert_success():
    results = _expert_rate([2, 3], per_category=5)
    assert len(results) == 60
    assert np.mean([r[0] for r in results]) >= 0.99
    assert np.mean([r[1] for r in results]) < 0.25  # stops well inside the 1 m radius
    assert all(r[2] for r in results)  # faces the goal heading at STOP, so it sees the goal image


@pytest.mark.slow
def test_expert_success_many_scenes():
    results = _expert_rate(range(10, 20), per_category=5)
    assert np.mean([r[0] for r in results]) >= 0.99


def test_expert_in_empty_room_is_efficient():
    nav = NavGrid(custom_scene(6.0, 6.0))
    follower = ShortestPathFollower(nav, (5.0, 5.0), 0.0)
    s = AgentState(1.0, 1.0, 6)
    walked = 0.0
    for _ in range(100):
        a = follower.next_action(s)
        if a == STOP:
            break
        new, collided = step_agent(nav, s, a)
        assert not collided
        walked += math.dist(new.position, s.position)
        s = new
    ell = math.hypot(4.0, 4.0)
    assert a == STOP and s.heading_index == 0
    assert math.dist(s.position, (5.0, 5.0)) <= 0.25
    assert walked < 1.08 * ell
