"""The exploring expert: an agent that knows only what its own depth camera has shown it.

It keeps an occupancy map on the scene's 10 cm grid, built from the depth images it renders along
its path, and knows neither the scene map nor the goal position until the goal comes into view
(`visibility.in_view`: inside the field of view, not behind a wall, within `view_range`; with
`trigger="overlap"`, once the goal image's content is in view instead, `visibility.view_overlap` of
at least `OVERLAP_SEEN`, the goal within `view_range`: a switch a camera can see). Until then
it walks to the frontier of its own map that is cheapest to reach, counting a frontier's distance
from the start too (`start_weight`: the search spreads outwards from where it began instead of
leaving unexplored pockets behind); afterwards it walks to the goal on its own map and
stops as the oracle does (within `stop_radius`, turn to the goal heading, STOP).

Mapping. Every depth pixel is back-projected to a 3D point. A point on the floor (height ~ 0) marks
its cell as seen floor; any other point below the ceiling (wall faces, furniture sides and tops)
marks its cell as an obstacle, pushed 0.1 mm along the ray (less than any cell corner a ray clips)
so that a point on a face lands in the cell behind it. The camera (1.25 m) sees over furniture but
not the floor within 1.25 m of itself, so a second pass walks each image column's ray at camera
height up to the wall it hits and marks those cells as explored (no wall there; furniture is found
by the pixels below the horizon once it is far enough away to be in view). Cells count as explored
only within `view_range`, so exploring brings every explored cell that close to the camera once.
Cells within `near_radius` of any visited position count as explored too, so the frontier never
sits under the agent's feet. A forward move that collided marks that move as blocked, and a cell in
the swept region ahead (not seen as floor, not stood on) as an obstacle.

Planning. Unknown cells count as free (optimistic). Cells whose centre is within the agent radius of
a mapped obstacle are blocked; a multi-source Dijkstra (8-connected, no corner cutting) from the
targets (the frontier cells, or the goal) gives a distance field, and the action is chosen greedily
on it like the oracle: for each of the 12 headings a forward step scored by the distance after the
step plus a small cost per turn, among steps the map says are collision-free.

Relabelling. `observe(state, collided)` updates the map from a pose (rendering its depth, or with a
given depth image) and `action()` says what the explorer would do there, without acting. The
decision is a function of the map and the seen-goal flag only, so replaying any path (the policy's,
for DAgger) through `observe` gives the labels the explorer would give along it (`relabel` does
that for a whole path). Nothing is random.

`python -m ignav.analysis.measure --episodes N` measures it (and the oracle) on test-range scenes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ignav.errors import IgnavError
from ignav.sim.agent import (
    AGENT_RADIUS,
    COS,
    FORWARD_STEP,
    NUM_HEADINGS,
    SIN,
    AgentState,
    disc_hits,
    heading_index,
    move_blocked,
)
from ignav.sim.heap import heap_pop, heap_push
from ignav.sim.render import Renderer
from ignav.sim.scenes import WALL_HEIGHT, Scene
from ignav.sim.visibility import goal_overlap, in_view, overlap_seen
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT

UNKNOWN, EXPLORED = 0, 1  # `seen` values
TRIGGERS = ("in_view", "overlap")  # ExplorerConfig.trigger
_EPS = 1e-4  # metres a back-projected point moves along its ray (into a face, back from the floor)
_FLOOR_Z = 0.02  # points below this height are floor
_CEIL_Z = WALL_HEIGHT - 0.02  # points above this are ceiling


@dataclass(frozen=True)
class ExplorerConfig:
    """Settings of the exploring expert.

    Args:
        view_range: the goal counts as seen once in view within this distance (m).
        start_weight: a frontier's cost is its path distance plus this times its straight-line
            distance from the start (0: nearest frontier; > 0 searches outwards from the start).
        stop_radius: walk to within this of the goal, turn to its heading, STOP (as the oracle).
        depth_size: width and height of the depth image it maps from (pixels).
        near_radius: cells within this of a visited position count as explored (m).
        turn_cost: score added per 30-degree turn needed to face a heading (m).
        hfov_deg: the camera's horizontal field of view (degrees).
        camera_height: the camera's height (m).
        agent_radius: the agent disc the planner inflates obstacles by (m).
        trigger: what makes the goal seen: "in_view" (its position in view) or "overlap" (the goal
            image's content in view, `visibility.view_overlap` >= OVERLAP_SEEN).
    """

    view_range: float = 4.0
    start_weight: float = 6.0
    stop_radius: float = 0.25
    depth_size: int = 64
    near_radius: float = 0.5
    turn_cost: float = 0.05
    hfov_deg: float = 90.0
    camera_height: float = 1.25
    agent_radius: float = AGENT_RADIUS
    trigger: str = "in_view"

    def __post_init__(self) -> None:
        if self.trigger not in TRIGGERS:
            raise IgnavError(f"explorer trigger={self.trigger!r}: choose one of {list(TRIGGERS)}")
        if not (isinstance(self.view_range, int | float) and self.view_range > 0):
            raise IgnavError(
                f"explorer view_range must be a positive distance (m), got {self.view_range!r}"
            )
        if not self.stop_radius > 0:
            raise IgnavError(f"explorer stop_radius must be positive, got {self.stop_radius!r}")
        if (
            isinstance(self.depth_size, bool)
            or not isinstance(self.depth_size, int)
            or self.depth_size < 8
        ):
            raise IgnavError(
                f"explorer depth_size must be an integer >= 8, got {self.depth_size!r}"
            )
        if not self.start_weight >= 0:
            raise IgnavError(f"explorer start_weight must be >= 0, got {self.start_weight!r}")
        if not self.near_radius >= 0:
            raise IgnavError(f"explorer near_radius must be >= 0, got {self.near_radius!r}")


# ---------------------------------------------------------------------------- mapping kernels
@numba.njit(cache=True)
def _mark(grid, cell, x, y, value):
    ny, nx = grid.shape
    i, j = math.floor(y / cell), math.floor(x / cell)
    if 0 <= i < ny and 0 <= j < nx:
        grid[i, j] = value
        return True
    return False


@numba.njit(cache=True)
def _integrate_depth(depth, x, y, heading, tan_half, cam_h, cell, max_range, occ, seen, floor):
    """Back-project a perpendicular depth image taken at (x, y, heading) into the map arrays.

    Obstacles and floor are mapped at any distance; cells count as explored only within max_range.
    """
    H, W = depth.shape
    f = 0.5 * W / tan_half
    hz = 0.5 * H
    dirx, diry = math.cos(heading), math.sin(heading)
    rightx, righty = diry, -dirx
    hrow = H // 2 - 1  # just above the horizon: passes over all furniture, ends on a wall
    ny, nx = occ.shape
    for c in range(W):
        s = (2.0 * (c + 0.5) / W - 1.0) * tan_half
        rdx = dirx + rightx * s
        rdy = diry + righty * s
        nrm = math.hypot(rdx, rdy)
        ux, uy = rdx / nrm, rdy / nrm
        tw = depth[hrow, c]
        if math.isfinite(tw):
            length = min(tw * nrm - _EPS, max_range)
            n = int(length / (0.5 * cell)) + 1
            for k in range(n + 1):
                d = min(k * 0.5 * cell, length)
                i = math.floor((y + uy * d) / cell)
                j = math.floor((x + ux * d) / cell)
                if 0 <= i < ny and 0 <= j < nx:
                    seen[i, j] = EXPLORED
        for r in range(H):
            t = depth[r, c]
            if not math.isfinite(t):
                continue
            z = cam_h - (r + 0.5 - hz) * t / f
            if z > _CEIL_Z:
                continue
            px, py = x + rdx * t, y + rdy * t
            if z < _FLOOR_Z:
                px, py = px - ux * _EPS, py - uy * _EPS
                i, j = math.floor(py / cell), math.floor(px / cell)
                if 0 <= i < ny and 0 <= j < nx:
                    floor[i, j] = 1
                    if t * nrm <= max_range:
                        seen[i, j] = EXPLORED
            else:
                px, py = px + ux * _EPS, py + uy * _EPS
                i, j = math.floor(py / cell), math.floor(px / cell)
                if 0 <= i < ny and 0 <= j < nx:
                    occ[i, j] = 1
                    if t * nrm <= max_range:
                        seen[i, j] = EXPLORED


@numba.njit(cache=True)
def _mark_disc(grid, cell, x, y, radius, value):
    """Set every cell whose square overlaps the disc to `value`."""
    ny, nx = grid.shape
    r2 = radius * radius
    for i in range(
        max(math.floor((y - radius) / cell), 0), min(math.floor((y + radius) / cell), ny - 1) + 1
    ):
        for j in range(
            max(math.floor((x - radius) / cell), 0),
            min(math.floor((x + radius) / cell), nx - 1) + 1,
        ):
            dx = max(j * cell - x, 0.0, x - (j + 1) * cell)
            dy = max(i * cell - y, 0.0, y - (i + 1) * cell)
            if dx * dx + dy * dy < r2:
                grid[i, j] = value


# ---------------------------------------------------------------------------- planning kernels
@numba.njit(cache=True)
def _passable(occ, cell, radius):
    """bool [ny, nx]: the agent disc fits at the cell centre given the mapped obstacles."""
    ny, nx = occ.shape
    out = np.zeros((ny, nx), np.bool_)
    for i in range(ny):
        for j in range(nx):
            out[i, j] = not disc_hits(occ, cell, (j + 0.5) * cell, (i + 0.5) * cell, radius)
    return out


@numba.njit(cache=True)
def _frontier_sources(passable, seen, occ):
    """Flat indices of passable, explored, obstacle-free cells with an unexplored 4-neighbour."""
    ny, nx = seen.shape
    out = np.empty(ny * nx, np.int64)
    n = 0
    for i in range(1, ny - 1):
        for j in range(1, nx - 1):
            if not passable[i, j] or seen[i, j] != EXPLORED or occ[i, j]:
                continue
            if (
                seen[i - 1, j] == UNKNOWN
                or seen[i + 1, j] == UNKNOWN
                or seen[i, j - 1] == UNKNOWN
                or seen[i, j + 1] == UNKNOWN
            ):
                out[n] = i * nx + j
                n += 1
    return out[:n]


@numba.njit(cache=True)
def _dijkstra(passable, cell, src, src_cost):
    """Multi-source Dijkstra over passable cells, 8-connected without corner cutting: [ny, nx]."""
    ny, nx = passable.shape
    n = ny * nx
    g = np.full(n, np.inf)
    done = np.zeros(n, np.bool_)
    cap = 8 * n + src.shape[0] + 8
    hk = np.empty(cap)
    hv = np.empty(cap, np.int64)
    size = 0
    for k in range(src.shape[0]):
        s, v = src[k], src_cost[k]
        if v < g[s]:
            g[s] = v
            size = heap_push(hk, hv, size, v, s)
    di8 = (1, -1, 0, 0, 1, 1, -1, -1)
    dj8 = (0, 0, 1, -1, 1, -1, 1, -1)
    diag = math.sqrt(2.0) * cell
    while size > 0:
        key, s, size = heap_pop(hk, hv, size)
        if done[s] or key > g[s]:
            continue
        done[s] = True
        si, sj = s // nx, s % nx
        for d in range(8):
            a, b = si + di8[d], sj + dj8[d]
            if a < 0 or b < 0 or a >= ny or b >= nx or not passable[a, b]:
                continue
            if d >= 4 and not (passable[a, sj] and passable[si, b]):
                continue
            nb = a * nx + b
            v = key + (diag if d >= 4 else cell)
            if v < g[nb] and size < cap:
                g[nb] = v
                size = heap_push(hk, hv, size, v, nb)
    return g.reshape(ny, nx)


@numba.njit(cache=True)
def _lookup(g, cell, x, y):
    """Distance of a point: min over the 3x3 cells around it of g(cell) + |point - cell centre|."""
    ny, nx = g.shape
    i, j = math.floor(y / cell), math.floor(x / cell)
    best = np.inf
    for a in range(i - 1, i + 2):
        for b in range(j - 1, j + 2):
            if 0 <= a < ny and 0 <= b < nx and math.isfinite(g[a, b]):
                v = g[a, b] + math.hypot(x - (b + 0.5) * cell, y - (a + 0.5) * cell)
                if v < best:
                    best = v
    return best


@numba.njit(cache=True)
def _choose_heading(g, occ, cell, radius, x, y, cur, turn_cost, blocked):
    """(best heading or -1, distance now): greedy one-step descent, then a two-step escape."""
    d0 = _lookup(g, cell, x, y)
    best_h, best_s = -1, np.inf
    for h in range(NUM_HEADINGS):
        if blocked[h]:
            continue
        x1, y1 = x + FORWARD_STEP * COS[h], y + FORWARD_STEP * SIN[h]
        d1 = _lookup(g, cell, x1, y1)
        if not d1 < d0 - 1e-6:
            continue
        turns = (h - cur) % NUM_HEADINGS
        turns = min(turns, NUM_HEADINGS - turns)
        s = d1 + turn_cost * turns
        if s < best_s and not move_blocked(occ, cell, x, y, x1, y1, radius):
            best_h, best_s = h, s
    if best_h >= 0 or not math.isfinite(d0):
        return best_h, d0
    best = d0 - 1e-6
    for h1 in range(NUM_HEADINGS):
        if blocked[h1]:
            continue
        x1, y1 = x + FORWARD_STEP * COS[h1], y + FORWARD_STEP * SIN[h1]
        if move_blocked(occ, cell, x, y, x1, y1, radius):
            continue
        for h2 in range(NUM_HEADINGS):
            x2, y2 = x1 + FORWARD_STEP * COS[h2], y1 + FORWARD_STEP * SIN[h2]
            d2 = _lookup(g, cell, x2, y2)
            if d2 < best and not move_blocked(occ, cell, x1, y1, x2, y2, radius):
                best, best_h = d2, h1
    return best_h, d0


def _turn_towards(cur: int, target: int) -> int:
    diff = (target - cur) % NUM_HEADINGS
    if diff == 0:
        return STOP
    return TURN_LEFT if diff <= NUM_HEADINGS // 2 else TURN_RIGHT


# ---------------------------------------------------------------------------- the expert
class ExplorerExpert:
    """Frontier-exploring, map-building expert for one episode (see the module docstring).

    Executing: `next_action(state, collided)` per step, with `collided` the env's flag for the
    previous action. Relabelling: `observe(state, collided)` for each visited state in order, and
    `action()` for the label at the last observed one.
    """

    def __init__(
        self,
        scene: Scene,
        goal_xy: tuple[float, float],
        goal_heading_rad: float,
        cfg: ExplorerConfig | None = None,
        renderer: Renderer | None = None,
    ) -> None:
        self.cfg = cfg or ExplorerConfig()
        self.scene = scene
        self.cell = float(scene.cell)
        self._goal = (float(goal_xy[0]), float(goal_xy[1]))
        self._goal_heading = float(goal_heading_rad)
        self._goal_heading_index = heading_index(goal_heading_rad)
        c = self.cfg
        if renderer is None:
            renderer = Renderer(scene, c.depth_size, c.depth_size, c.hfov_deg, c.camera_height)
        self.renderer = renderer
        self._tan_half = math.tan(math.radians(renderer.hfov_deg) / 2.0)
        shape = scene.kind.shape
        self.occ = np.zeros(shape, np.uint8)  # 1: an obstacle was seen (or bumped into) here
        self.seen = np.zeros(shape, np.uint8)  # EXPLORED: looked at (or stood near)
        self.floor = np.zeros(shape, np.uint8)  # 1: seen as floor or stood on (known free)
        self.goal_seen = False
        self.state: AgentState | None = None
        self.origin: tuple[float, float] | None = None  # the first observed position
        self._blocked: set[tuple[float, float, int]] = set()
        self.num_observations = 0

    # -- what it knows --------------------------------------------------------------------
    @property
    def goal(self) -> tuple[float, float] | None:
        """The goal position, once it has been in view (None before)."""
        return self._goal if self.goal_seen else None

    def observe(self, state: AgentState, collided: bool = False, depth: np.ndarray | None = None):
        """Update the map from `state` (its depth view, rendered unless given).

        `collided`: the previous action was a forward move from the previously observed state
        that was blocked (the env's info["collided"]).
        """
        prev = self.state
        if collided and prev is not None:
            self._record_collision(prev)
        x, y, h = float(state.x), float(state.y), state.heading_index % NUM_HEADINGS
        heading = state.heading
        if depth is None:
            depth = self.renderer.render_depth(x, y, heading)
        cam_h = self.renderer.camera_height
        _integrate_depth(
            np.ascontiguousarray(depth, np.float32), x, y, heading, self._tan_half, cam_h,
            self.cell, self.cfg.view_range, self.occ, self.seen, self.floor,
        )  # fmt: skip
        r = self.cfg.agent_radius
        # Where the agent stands is free, whatever the map said (a collision guess may be wrong).
        _mark_disc(self.floor, self.cell, x, y, r, 1)
        _mark_disc(self.occ, self.cell, x, y, r, 0)
        if self.cfg.near_radius > 0:
            _mark_disc(self.seen, self.cell, x, y, self.cfg.near_radius, EXPLORED)
        if not self.goal_seen:
            self.goal_seen = self._sees_goal(x, y, heading)
        self.state = AgentState(x, y, h)
        if self.origin is None:
            self.origin = (x, y)
        self.num_observations += 1

    def _sees_goal(self, x: float, y: float, heading: float) -> bool:
        c, hfov = self.cfg, self.renderer.hfov_deg
        if c.trigger == "in_view":
            return in_view(self.scene, x, y, heading, *self._goal, hfov, c.view_range)
        if math.hypot(self._goal[0] - x, self._goal[1] - y) > c.view_range:
            return False
        goal = (*self._goal, self._goal_heading)
        return bool(
            overlap_seen(goal_overlap(self.scene, x, y, heading, *goal, hfov, c.camera_height))
        )

    def _record_collision(self, prev: AgentState) -> None:
        h = prev.heading_index % NUM_HEADINGS
        self._blocked.add((prev.x, prev.y, h))
        # Mark a cell where the disc's front would have been: from the end of the move back, the
        # first one not known to be free (the obstacle is somewhere in the swept region).
        r = self.cfg.agent_radius
        for k in range(6):
            d = FORWARD_STEP + r - 0.02 - 0.05 * k
            px, py = prev.x + COS[h] * d, prev.y + SIN[h] * d
            i, j = math.floor(py / self.cell), math.floor(px / self.cell)
            if 0 <= i < self.occ.shape[0] and 0 <= j < self.occ.shape[1] and not self.floor[i, j]:
                self.occ[i, j] = 1
                return

    # -- what it would do -----------------------------------------------------------------
    def action(self) -> int:
        """The explorer's action at the last observed state (no side effects)."""
        if self.state is None:
            raise IgnavError("ExplorerExpert.action() before any observe(): nothing seen yet")
        s, c = self.state, self.cfg
        cur = s.heading_index
        passable = _passable(self.occ, self.cell, c.agent_radius)
        blocked = np.array(
            [(s.x, s.y, h) in self._blocked for h in range(NUM_HEADINGS)], dtype=np.bool_
        )
        if self.goal_seen:
            g = self._field(passable, self._goal_sources(passable))
            h, d0 = _choose_heading(
                g, self.occ, self.cell, c.agent_radius, s.x, s.y, cur, c.turn_cost, blocked
            )
            if math.isfinite(d0):
                if d0 > c.stop_radius and h >= 0:
                    return MOVE_FORWARD if h == cur else _turn_towards(cur, h)
                # At the goal (or stuck with no improving move): finish with the goal heading.
                return _turn_towards(cur, self._goal_heading_index)
            # The goal is unreachable on this map: explore more.
        src = _frontier_sources(passable, self.seen, self.occ)
        if src.size == 0:
            return STOP  # nothing left to explore and no goal in sight
        g = self._field(passable, (src, self._frontier_costs(src)))
        h, d0 = _choose_heading(
            g, self.occ, self.cell, c.agent_radius, s.x, s.y, cur, c.turn_cost, blocked
        )
        if h < 0:
            return STOP if not math.isfinite(d0) else TURN_LEFT
        return MOVE_FORWARD if h == cur else _turn_towards(cur, h)

    def next_action(self, state: AgentState, collided: bool = False) -> int:
        """Observe `state`, then act (the executing expert)."""
        self.observe(state, collided)
        return self.action()

    def reset(self) -> None:
        """Re-plan from wherever the agent is (the oracle's interface): decisions are a function of
        the map, so there is nothing to forget; the map is kept."""

    def _field(self, passable, sources) -> np.ndarray:
        src, cost = sources
        return _dijkstra(passable, self.cell, src.astype(np.int64), cost.astype(np.float64))

    def _frontier_costs(self, src: np.ndarray) -> np.ndarray:
        """Source costs of frontier cells: start_weight x straight-line distance from the start."""
        w = self.cfg.start_weight
        if w == 0:
            return np.zeros(src.size)
        nx = self.occ.shape[1]
        fx = (src % nx + 0.5) * self.cell
        fy = (src // nx + 0.5) * self.cell
        return w * np.hypot(fx - self.origin[0], fy - self.origin[1])

    def _goal_sources(self, passable) -> tuple[np.ndarray, np.ndarray]:
        """Passable cells within 0.25 m of the goal, at their distance to it."""
        gx, gy = self._goal
        ny, nx = passable.shape
        i0, j0 = math.floor(gy / self.cell), math.floor(gx / self.cell)
        src, cost = [], []
        for i in range(i0 - 3, i0 + 4):
            for j in range(j0 - 3, j0 + 4):
                if 0 <= i < ny and 0 <= j < nx and passable[i, j]:
                    d = math.hypot((j + 0.5) * self.cell - gx, (i + 0.5) * self.cell - gy)
                    if d <= 0.25:
                        src.append(i * nx + j)
                        cost.append(d)
        return np.array(src, np.int64), np.array(cost, np.float64)


def relabel(
    scene: Scene,
    goal_xy: tuple[float, float],
    goal_heading_rad: float,
    states,
    collided=None,
    cfg: ExplorerConfig | None = None,
) -> list[int]:
    """The explorer's label at each state of a visited path, each from the map built up to it.

    `states`: AgentStates (or (x, y, heading_rad) triples) in visiting order; `collided[t]`: the
    action taken before state t was a blocked forward move (the env's info["collided"] of step t-1).
    """
    ex = ExplorerExpert(scene, goal_xy, goal_heading_rad, cfg)
    flags = [False] * len(states) if collided is None else [bool(c) for c in collided]
    if len(flags) != len(states):
        raise IgnavError(f"relabel: {len(states)} states but {len(flags)} collided flags")
    labels = []
    for s, c in zip(states, flags, strict=True):
        if not isinstance(s, AgentState):
            s = AgentState(float(s[0]), float(s[1]), heading_index(float(s[2])))
        ex.observe(s, c)
        labels.append(ex.action())
    return labels
