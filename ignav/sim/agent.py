"""Agent dynamics: a disc of radius 0.1 m that moves 0.25 m forward or turns by 30 degrees.

Headings are kept as an integer index (multiples of 30 degrees, 0 = +x, counter-clockwise) so that
twelve left turns land exactly on the start heading. The forward-step table holds exact values
(0, +-0.5, +-1, +-sqrt(3)/2) for the same reason. A forward move is checked along its whole sweep
(every 5 cm) against the scene grid, so it can never tunnel through a thin wall; a blocked move
leaves the agent where it was and reports `collided` (no sliding, as in Habitat's default);
`collision_kind` says what it bumped into (a wall or furniture, the paper's low obstacles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ignav.errors import IgnavError
from ignav.sim.scenes import FURNITURE, WALL
from ignav.task import ACTION_NAMES, MOVE_FORWARD, NUM_ACTIONS, TURN_LEFT, TURN_RIGHT

NUM_HEADINGS = 12
TURN_ANGLE = math.pi / 6
FORWARD_STEP = 0.25
AGENT_RADIUS = 0.1
HEADINGS = tuple(k * TURN_ANGLE for k in range(NUM_HEADINGS))  # canonical radians per index
_R3 = math.sqrt(3.0) / 2.0
COS = np.array([1.0, _R3, 0.5, 0.0, -0.5, -_R3, -1.0, -_R3, -0.5, 0.0, 0.5, _R3])
SIN = np.array([0.0, 0.5, _R3, 1.0, _R3, 0.5, 0.0, -0.5, -_R3, -1.0, -_R3, -0.5])
_SWEEP = 0.05  # collision sub-step along a forward move (m)


@dataclass(frozen=True)
class AgentState:
    """Agent pose: position in metres and heading as an index of 30-degree steps."""

    x: float
    y: float
    heading_index: int

    @property
    def heading(self) -> float:
        """Heading in radians, in [0, 2*pi)."""
        return HEADINGS[self.heading_index % NUM_HEADINGS]

    @property
    def position(self) -> tuple[float, float]:
        """(x, y) in metres."""
        return (self.x, self.y)


def heading_index(heading_rad: float, tol: float = 1e-4) -> int:
    """The 30-degree index of a heading in radians; IgnavError if it is not a multiple of 30 degrees."""
    k = heading_rad / TURN_ANGLE
    idx = round(k)
    if not math.isfinite(k) or abs(k - idx) > tol:
        raise IgnavError(f"heading {heading_rad!r} rad is not a multiple of 30 degrees")
    return idx % NUM_HEADINGS


def heading_rad(index: int) -> float:
    """Canonical radians of a heading index."""
    return HEADINGS[int(index) % NUM_HEADINGS]


def check_action(action) -> int:
    """The action as an int in 0..3; IgnavError for anything else."""
    if isinstance(action, bool | np.bool_):
        raise IgnavError(f"invalid action {action!r}: expected an integer in 0..{NUM_ACTIONS - 1}")
    if isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        action = action.item()
    if not isinstance(action, int | np.integer) or not 0 <= int(action) < NUM_ACTIONS:
        raise IgnavError(
            f"invalid action {action!r}: expected an integer in 0..{NUM_ACTIONS - 1} "
            f"({', '.join(f'{i} {n}' for i, n in enumerate(ACTION_NAMES))})"
        )
    return int(action)


@numba.njit(cache=True)
def disc_hits(occ, cell, x, y, r):
    """True if a disc at (x, y) of radius r overlaps an occupied cell or leaves the grid."""
    ny, nx = occ.shape
    if x - r < 0.0 or y - r < 0.0 or x + r > nx * cell or y + r > ny * cell:
        return True
    j0 = math.floor((x - r) / cell)
    j1 = math.floor((x + r) / cell)
    i0 = math.floor((y - r) / cell)
    i1 = math.floor((y + r) / cell)
    r2 = r * r
    for i in range(max(i0, 0), min(i1, ny - 1) + 1):
        for j in range(max(j0, 0), min(j1, nx - 1) + 1):
            if occ[i, j]:
                dx = max(j * cell - x, 0.0, x - (j + 1) * cell)
                dy = max(i * cell - y, 0.0, y - (i + 1) * cell)
                if dx * dx + dy * dy < r2:
                    return True
    return False


@numba.njit(cache=True)
def move_blocked(occ, cell, x0, y0, x1, y1, r):
    """True if the disc hits anything anywhere along the segment (x0, y0) -> (x1, y1)."""
    n = math.ceil(math.hypot(x1 - x0, y1 - y0) / _SWEEP)
    for k in range(1, n + 1):
        t = k / n
        if disc_hits(occ, cell, x0 + t * (x1 - x0), y0 + t * (y1 - y0), r):
            return True
    return False


def _geometry(scene_or_nav):
    """(occupancy, cell size, radius) from a Scene or a NavGrid."""
    scene = getattr(scene_or_nav, "scene", scene_or_nav)
    radius = getattr(scene_or_nav, "agent_radius", AGENT_RADIUS)
    return scene.occupied, scene.cell, radius


def can_stand(scene_or_nav, x: float, y: float) -> bool:
    """True if the agent disc fits at (x, y)."""
    occ, cell, radius = _geometry(scene_or_nav)
    return not disc_hits(occ, cell, float(x), float(y), radius)


# What a blocked forward move bumped into (`collision_kind`): a scene cell kind's name.
COLLISION_KINDS = {WALL: "wall", FURNITURE: "furniture"}


def collision_kind(scene_or_nav, state: AgentState) -> str | None:
    """What a forward move from `state` bumps into: "wall", "furniture", or None when it is free.

    At the first blocked point of the move's sweep, the nearest occupied cell that the disc
    overlaps names the kind (a tie goes to the wall); leaving the grid counts as a wall.
    """
    occ, cell, r = _geometry(scene_or_nav)
    kinds = getattr(scene_or_nav, "scene", scene_or_nav).kind
    k = state.heading_index % NUM_HEADINGS
    x0, y0 = state.x, state.y
    x1, y1 = x0 + FORWARD_STEP * COS[k], y0 + FORWARD_STEP * SIN[k]
    n = math.ceil(math.hypot(x1 - x0, y1 - y0) / _SWEEP)  # the sweep points of move_blocked
    for step in range(1, n + 1):
        t = step / n
        x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        if disc_hits(occ, cell, x, y, r):
            return COLLISION_KINDS[_nearest_kind(occ, kinds, cell, x, y, r)]
    return None


def _nearest_kind(occ, kinds, cell: float, x: float, y: float, r: float) -> int:
    """Kind of the nearest occupied cell overlapping the disc at (x, y); WALL on ties or off-grid."""
    ny, nx = occ.shape
    best = (math.inf, WALL)
    for i in range(max(math.floor((y - r) / cell), 0), min(math.floor((y + r) / cell), ny - 1) + 1):
        for j in range(
            max(math.floor((x - r) / cell), 0), min(math.floor((x + r) / cell), nx - 1) + 1
        ):
            if not occ[i, j]:
                continue
            ex = max(j * cell - x, 0.0, x - (j + 1) * cell)
            ey = max(i * cell - y, 0.0, y - (i + 1) * cell)
            d2, kind = ex * ex + ey * ey, int(kinds[i, j])
            if d2 < r * r and (d2, kind != WALL) < (best[0], best[1] != WALL):
                best = (d2, kind)
    return best[1]


def step_agent(scene_or_nav, state: AgentState, action: int) -> tuple[AgentState, bool]:
    """Apply one action; returns (new_state, collided). STOP leaves the state unchanged."""
    action = check_action(action)
    if action == MOVE_FORWARD:
        occ, cell, radius = _geometry(scene_or_nav)
        k = state.heading_index % NUM_HEADINGS
        nx = state.x + FORWARD_STEP * COS[k]
        ny = state.y + FORWARD_STEP * SIN[k]
        if move_blocked(occ, cell, state.x, state.y, nx, ny, radius):
            return state, True
        return AgentState(float(nx), float(ny), k), False
    if action == TURN_LEFT:
        return AgentState(state.x, state.y, (state.heading_index + 1) % NUM_HEADINGS), False
    if action == TURN_RIGHT:
        return AgentState(state.x, state.y, (state.heading_index - 1) % NUM_HEADINGS), False
    return state, False
