"""Agent dynamics: hand-computed moves and turns, collisions, no passing through obstacles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.agent import (
    AgentState,
    can_stand,
    collision_kind,
    heading_index,
    move_blocked,
    step_agent,
)
from ignav.sim.scenes import custom_scene
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT

ROOM = custom_scene(4.0, 3.0, boxes=[(2.0, 1.0, 3.0, 2.0, 0.5)], walls=[(1.0, 2.5, 1.1, 3.1)])


@pytest.mark.parametrize(
    ("k", "dx", "dy"),
    [
        (0, 0.25, 0.0),
        (3, 0.0, 0.25),
        (6, -0.25, 0.0),
        (9, 0.0, -0.25),
        (1, 0.25 * math.sqrt(3) / 2, 0.125),
        (2, 0.125, 0.25 * math.sqrt(3) / 2),
    ],
)
def test_forward_moves_exactly_a_quarter_metre_along_heading(k, dx, dy):
    s = AgentState(1.0, 1.5, k)
    new, collided = step_agent(ROOM, s, MOVE_FORWARD)
    assert not collided
    assert new.heading_index == k
    assert math.isclose(new.x - s.x, dx, abs_tol=1e-12) and math.isclose(
        new.y - s.y, dy, abs_tol=1e-12
    )
    assert math.isclose(math.hypot(new.x - s.x, new.y - s.y), 0.25, rel_tol=1e-12)


def test_twelve_turns_return_to_start_heading():
    for action in (TURN_LEFT, TURN_RIGHT):
        s = AgentState(1.0, 1.5, 4)
        for i in range(12):
            s, collided = step_agent(ROOM, s, action)
            assert not collided and (s.x, s.y) == (1.0, 1.5)
            assert (s.heading_index == 4) == (i == 11)
        assert s.heading == AgentState(0, 0, 4).heading


def test_turn_direction_and_heading_radians():
    s, _ = step_agent(ROOM, AgentState(1.0, 1.5, 0), TURN_LEFT)
    assert s.heading_index == 1 and math.isclose(s.heading, math.pi / 6)
    s, _ = step_agent(ROOM, AgentState(1.0, 1.5, 0), TURN_RIGHT)
    assert s.heading_index == 11 and math.isclose(s.heading, 11 * math.pi / 6)


def test_stop_is_a_no_op():
    s = AgentState(1.0, 1.5, 3)
    assert step_agent(ROOM, s, STOP) == (s, False)


def test_blocked_by_wall_does_not_move():
    # Interior starts at x = 0.1; from x = 0.5 one step is fine, the next would overlap the wall.
    s, collided = step_agent(ROOM, AgentState(0.5, 1.5, 6), MOVE_FORWARD)
    assert not collided and math.isclose(s.x, 0.25)
    s2, collided = step_agent(ROOM, s, MOVE_FORWARD)
    assert collided and s2 == s


def test_blocked_by_furniture_without_sliding():
    # Box spans x 2.0..3.0: at x = 1.75 the disc edge is 0.15 m away; 0.25 m more would overlap.
    s, collided = step_agent(ROOM, AgentState(1.75, 1.5, 0), MOVE_FORWARD)
    assert collided and s == AgentState(1.75, 1.5, 0)
    # Diagonal into the box corner: blocked as well, no sliding along the side.
    s, collided = step_agent(ROOM, AgentState(1.8, 0.8, 1), MOVE_FORWARD)
    assert collided and (s.x, s.y) == (1.8, 0.8)


@pytest.mark.parametrize(
    ("state", "kind"),
    [
        (AgentState(0.25, 1.5, 6), "wall"),  # the outer wall at x = 0.1, facing -x
        (AgentState(1.75, 1.5, 0), "furniture"),  # the box at x = 2.0, facing +x
        (AgentState(1.8, 0.8, 1), "furniture"),  # diagonal into the box corner
        (AgentState(0.7, 2.9, 0), "wall"),  # the thin wall block at x = 1.0..1.1
        (AgentState(1.0, 1.5, 3), None),  # a free move
    ],
)
def test_collision_kind_names_what_a_blocked_move_hits(state, kind):
    assert collision_kind(ROOM, state) == kind
    assert step_agent(ROOM, state, MOVE_FORWARD)[1] == (kind is not None)


def test_sweep_catches_thin_wall_between_free_endpoints():
    # Both ends are free, but the segment crosses the 10 cm wall block at x = 1.0..1.1.
    assert can_stand(ROOM, 0.7, 2.9) and can_stand(ROOM, 1.4, 2.9)
    assert move_blocked(ROOM.occupied, ROOM.cell, 0.7, 2.9, 1.4, 2.9, 0.1)
    assert not move_blocked(ROOM.occupied, ROOM.cell, 0.7, 1.5, 1.4, 1.5, 0.1)


def _clear_reference(scene, x, y, r):
    """Independent numpy check: distance from (x, y) to every occupied cell square is >= r."""
    c = scene.cell
    i0, j0 = max(int(y / c) - 3, 0), max(int(x / c) - 3, 0)
    iy, ix = np.nonzero(scene.occupied[i0 : i0 + 7, j0 : j0 + 7])
    iy, ix = iy + i0, ix + j0
    dx = np.maximum(np.maximum(ix * c - x, 0.0), x - (ix + 1) * c)
    dy = np.maximum(np.maximum(iy * c - y, 0.0), y - (iy + 1) * c)
    return bool(iy.size == 0 or np.min(dx * dx + dy * dy) >= r * r - 1e-12)


def test_random_walk_never_enters_walls_or_furniture(scene, nav):
    rng = np.random.default_rng(0)
    comp = nav.largest_component
    i, j = np.argwhere(nav.labels == comp)[len(np.argwhere(nav.labels == comp)) // 2]
    s = AgentState(*nav.cell_center(int(i), int(j)), 0)
    moves = collisions = 0
    for _ in range(4000):
        a = int(rng.choice([MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT]))
        new, collided = step_agent(nav, s, a)
        collisions += collided
        if a == MOVE_FORWARD and not collided:
            moves += 1
            for t in np.linspace(0.0, 1.0, 11):
                assert _clear_reference(
                    scene, s.x + t * (new.x - s.x), s.y + t * (new.y - s.y), 0.1
                )
        s = new
    assert moves > 1000 and collisions > 50  # the walk really explored and really hit things


@pytest.mark.parametrize("bad", [4, -1, 1.0, "1", None, True, np.int64(7)])
def test_invalid_action(bad):
    with pytest.raises(IgnavError, match="invalid action"):
        step_agent(ROOM, AgentState(1.0, 1.5, 0), bad)


def test_numpy_integer_actions_accepted():
    s, _ = step_agent(ROOM, AgentState(1.0, 1.5, 0), np.int64(2))
    assert s.heading_index == 1


def test_heading_index_round_trip_and_errors():
    for k in range(12):
        assert heading_index(k * math.pi / 6) == k
    assert heading_index(-math.pi / 6) == 11
    with pytest.raises(IgnavError, match="30 degrees"):
        heading_index(0.3)


def test_collision_kind_agrees_with_step_agent_in_a_generated_scene(scene):
    rng = np.random.default_rng(1)
    ny, nx = scene.kind.shape
    seen = set()
    for _ in range(3000):
        x, y = rng.uniform(0, nx * scene.cell), rng.uniform(0, ny * scene.cell)
        if not can_stand(scene, x, y):
            continue
        s = AgentState(x, y, int(rng.integers(12)))
        kind = collision_kind(scene, s)
        assert step_agent(scene, s, MOVE_FORWARD)[1] == (kind is not None), s
        seen.add(kind)
    assert {None, "wall"} <= seen
