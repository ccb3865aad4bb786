"""Navigation: inflated occupancy grid, geodesic distance fields and the shortest-path follower expert.

Occupancy: a 5 cm grid whose cell is free when the agent disc (radius 0.1 m) centred there touches
no wall or furniture cell, i.e. the same test the agent dynamics use. Components are 4-connected
(diagonal moves may not cut corners, so 4- and 8-connectivity agree).

Distance field: an any-angle Dijkstra (Lazy Theta*) from the goal over the free cells. Every cell
keeps a parent it can see in a straight line, so distances are lengths of real polylines through
free space: never shorter than the straight line (geodesic >= euclidean holds exactly), equal to it
when the goal is visible (an empty room), and far closer to the true geodesic than an 8-connected
grid distance (which overestimates by up to 8%). Cells outside the goal's component stay infinite.
A query point uses its cell's parent: d(x, y) = g(parent) + |(x, y) - parent|.

Expert: greedy on the field, like Habitat's geodesic follower. For each of the 12 headings it scores
a forward step by the distance after the step plus a small cost per turn needed to face it, and
takes the first action towards the best one (turning the short way). Within `stop_radius` it turns
to the goal heading and calls STOP, so its last view is the goal image.
"""

from __future__ import annotations

import math
from collections import OrderedDict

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
from ignav.sim.scenes import Scene
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT

_SQRT2 = math.sqrt(2.0)
_FIELD_CACHE = 32  # distance fields kept per NavGrid (about 1.2 MB each for a 16 m scene)


@numba.njit(cache=True)
def _free_grid(occ, scene_cell, cell, radius, my, mx):
    free = np.zeros((my, mx), np.bool_)
    for i in range(my):
        for j in range(mx):
            free[i, j] = not disc_hits(occ, scene_cell, (j + 0.5) * cell, (i + 0.5) * cell, radius)
    return free


@numba.njit(cache=True)
def _label(free):
    """4-connected component labels (-1 blocked) and component sizes."""
    my, mx = free.shape
    labels = np.full((my, mx), -1, np.int32)
    stack = np.empty(my * mx, np.int64)
    sizes = []
    n = 0
    for i0 in range(my):
        for j0 in range(mx):
            if not free[i0, j0] or labels[i0, j0] >= 0:
                continue
            top = 0
            stack[0] = i0 * mx + j0
            labels[i0, j0] = n
            size = 0
            while top >= 0:
                v = stack[top]
                top -= 1
                size += 1
                i, j = v // mx, v % mx
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    a, b = i + di, j + dj
                    if 0 <= a < my and 0 <= b < mx and free[a, b] and labels[a, b] < 0:
                        labels[a, b] = n
                        top += 1
                        stack[top] = a * mx + b
            sizes.append(size)
            n += 1
    out = np.zeros(max(n, 1), np.int64)
    for k in range(n):
        out[k] = sizes[k]
    return labels, out[:n]


@numba.njit(cache=True)
def _line_free(free, cell, ax, ay, bx, by):
    """True if every grid cell the segment A->B passes through is free (Amanatides-Woo walk)."""
    my, mx = free.shape
    i, j = int(ay / cell), int(ax / cell)
    ti, tj = int(by / cell), int(bx / cell)
    dx, dy = bx - ax, by - ay
    if dx > 0:
        sj, tmx, tdx = 1, ((j + 1) * cell - ax) / dx, cell / dx
    elif dx < 0:
        sj, tmx, tdx = -1, (j * cell - ax) / dx, -cell / dx
    else:
        sj, tmx, tdx = 0, 2.0, 2.0
    if dy > 0:
        si, tmy, tdy = 1, ((i + 1) * cell - ay) / dy, cell / dy
    elif dy < 0:
        si, tmy, tdy = -1, (i * cell - ay) / dy, -cell / dy
    else:
        si, tmy, tdy = 0, 2.0, 2.0
    for _ in range(abs(ti - i) + abs(tj - j) + 2):
        if i < 0 or j < 0 or i >= my or j >= mx or not free[i, j]:
            return False
        if i == ti and j == tj:
            return True
        if tmx < tmy:
            tmx += tdx
            j += sj
        else:
            tmy += tdy
            i += si
    return i == ti and j == tj and free[i, j]


@numba.njit(cache=True)
def _theta_field(free, cell, gx, gy):
    """Lazy Theta* from the goal point: (g [my,mx] float64, parent [my*mx] int32)."""
    my, mx = free.shape
    n = my * mx
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int32)  # int32 halves the memory of cached fields
    closed = np.zeros(n, np.bool_)
    gi, gj = int(gy / cell), int(gx / cell)
    goal = gi * mx + gj
    if gi < 0 or gj < 0 or gi >= my or gj >= mx or not free[gi, gj]:
        return g.reshape(my, mx), parent
    cap = 8 * n + 8
    hk = np.empty(cap)
    hv = np.empty(cap, np.int64)
    size = 0
    g[goal] = 0.0
    parent[goal] = goal
    hk[0], hv[0], size = 0.0, goal, 1
    di8 = (1, -1, 0, 0, 1, 1, -1, -1)
    dj8 = (0, 0, 1, -1, 1, -1, 1, -1)
    while size > 0:
        key, s, size = heap_pop(hk, hv, size)
        if closed[s] or key > g[s]:
            continue
        si, sj = s // mx, s % mx
        sx, sy = (sj + 0.5) * cell, (si + 0.5) * cell
        p = parent[s]
        if p != s:
            px, py = _pos(p, goal, gx, gy, mx, cell)
            if not _line_free(free, cell, px, py, sx, sy):
                # Lazy Theta*: the assumed parent is not visible; take the best expanded neighbour.
                best, bp = np.inf, -1
                for d in range(8):
                    a, b = si + di8[d], sj + dj8[d]
                    if a < 0 or b < 0 or a >= my or b >= mx:
                        continue
                    nb = a * mx + b
                    if not closed[nb]:
                        continue
                    if d >= 4 and not (free[a, sj] and free[si, b]):
                        continue
                    nx_, ny_ = _pos(nb, goal, gx, gy, mx, cell)
                    v = g[nb] + math.hypot(sx - nx_, sy - ny_)
                    if v < best:
                        best, bp = v, nb
                if bp >= 0:
                    g[s], parent[s] = best, bp
        closed[s] = True
        p = parent[s]
        px, py = _pos(p, goal, gx, gy, mx, cell)
        for d in range(8):
            a, b = si + di8[d], sj + dj8[d]
            if a < 0 or b < 0 or a >= my or b >= mx or not free[a, b]:
                continue
            if d >= 4 and not (free[a, sj] and free[si, b]):
                continue  # no corner cutting
            nb = a * mx + b
            if closed[nb]:
                continue
            v = g[p] + math.hypot((b + 0.5) * cell - px, (a + 0.5) * cell - py)
            if v < g[nb]:
                g[nb], parent[nb] = v, p
                size = heap_push(hk, hv, size, v, nb)
    return g.reshape(my, mx), parent


@numba.njit(cache=True)
def _pos(idx, goal, gx, gy, mx, cell):
    if idx == goal:
        return gx, gy
    return (idx % mx + 0.5) * cell, (idx // mx + 0.5) * cell


@numba.njit(cache=True)
def _query(g, parent, goal, gx, gy, cell, xs, ys, out):
    """Distances of points: g(parent) + |point - parent|; blocked cells borrow a free neighbour's parent."""
    my, mx = g.shape
    gf = g.reshape(-1)
    for k in range(xs.shape[0]):
        x, y = xs[k], ys[k]
        i, j = math.floor(y / cell), math.floor(x / cell)
        best = np.inf
        # Radius 0 first; only if the point's own cell is unreached look up to 2 cells around it
        # (a pose the agent can stand at may have its cell centre just inside the inflation).
        for rad in range(3):
            for a in range(i - rad, i + rad + 1):
                for b in range(j - rad, j + rad + 1):
                    if a < 0 or b < 0 or a >= my or b >= mx:
                        continue
                    if max(abs(a - i), abs(b - j)) != rad:
                        continue
                    c = a * mx + b
                    if not math.isfinite(gf[c]):
                        continue
                    p = parent[c]
                    px, py = _pos(p, goal, gx, gy, mx, cell)
                    v = gf[p] + math.hypot(x - px, y - py)
                    if v < best:
                        best = v
            if math.isfinite(best):
                break
        out[k] = best


class DistanceField:
    """Geodesic distance to one goal point over a NavGrid (inf where unreachable)."""

    def __init__(self, nav: NavGrid, goal_xy: tuple[float, float]) -> None:
        self.nav = nav
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.g, self.parent = _theta_field(nav.free, nav.cell, self.goal[0], self.goal[1])
        gi, gj = math.floor(self.goal[1] / nav.cell), math.floor(self.goal[0] / nav.cell)
        my, mx = nav.free.shape
        self._goal_idx = gi * mx + gj
        self.component = int(nav.labels[gi, gj]) if 0 <= gi < my and 0 <= gj < mx else -1
        self._one_x = np.zeros(1)
        self._one_y = np.zeros(1)
        self._one_out = np.zeros(1)

    def distance(self, x: float, y: float) -> float:
        """Geodesic distance from (x, y) to the goal in metres (inf if unreachable)."""
        self._one_x[0], self._one_y[0] = x, y
        _query(
            self.g,
            self.parent,
            self._goal_idx,
            self.goal[0],
            self.goal[1],
            self.nav.cell,
            self._one_x,
            self._one_y,
            self._one_out,
        )
        return float(self._one_out[0])

    def distances(self, xy: np.ndarray) -> np.ndarray:
        """Vectorised `distance` for points [N, 2]."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        out = np.empty(len(xy))
        _query(
            self.g,
            self.parent,
            self._goal_idx,
            self.goal[0],
            self.goal[1],
            self.nav.cell,
            np.ascontiguousarray(xy[:, 0]),
            np.ascontiguousarray(xy[:, 1]),
            out,
        )
        return out

    def max_distance(self) -> float:
        """Largest finite distance in the field (0 when the goal is blocked)."""
        finite = self.g[np.isfinite(self.g)]
        return float(finite.max()) if finite.size else 0.0

    def shortest_path(self, start_xy: tuple[float, float]) -> list[tuple[float, float]]:
        """Polyline from `start_xy` to the goal along parent pointers ([] if unreachable)."""
        x, y = float(start_xy[0]), float(start_xy[1])
        if not math.isfinite(self.distance(x, y)):
            return []
        nav, mx = self.nav, self.nav.free.shape[1]
        cell = nav.cell
        i, j = math.floor(y / cell), math.floor(x / cell)
        c = i * mx + j
        if not (0 <= i < nav.free.shape[0] and 0 <= j < mx) or not math.isfinite(
            self.g.reshape(-1)[c]
        ):
            # Same fallback as the query: the nearest reached cell around the point.
            best, c = np.inf, -1
            for a in range(i - 2, i + 3):
                for b in range(j - 2, j + 3):
                    if 0 <= a < nav.free.shape[0] and 0 <= b < mx and math.isfinite(self.g[a, b]):
                        v = self.g[a, b] + math.hypot(x - (b + 0.5) * cell, y - (a + 0.5) * cell)
                        if v < best:
                            best, c = v, a * mx + b
        path = [(x, y)]
        p = int(self.parent[c])
        for _ in range(self.parent.size):
            px, py = _pos(p, self._goal_idx, self.goal[0], self.goal[1], mx, cell)
            path.append((float(px), float(py)))
            if p == self._goal_idx:
                break
            p = int(self.parent[p])
        return path


class NavGrid:
    """Occupancy grid inflated by the agent radius, with components and cached distance fields."""

    def __init__(
        self, scene: Scene, cell: float = 0.05, agent_radius: float = AGENT_RADIUS
    ) -> None:
        if not 0.01 <= cell <= 0.25:
            raise IgnavError(f"nav cell size must lie in [0.01, 0.25] m, got {cell}")
        if not 0.0 <= agent_radius <= 1.0:
            raise IgnavError(f"agent_radius must lie in [0, 1] m, got {agent_radius}")
        self.scene = scene
        self.cell = float(cell)
        self.agent_radius = float(agent_radius)
        _, _, xmax, ymax = scene.bounds
        my, mx = round(ymax / self.cell), round(xmax / self.cell)
        self.free = _free_grid(scene.occupied, scene.cell, self.cell, self.agent_radius, my, mx)
        self.labels, self.component_sizes = _label(self.free)
        self.largest_component = (
            int(np.argmax(self.component_sizes)) if self.component_sizes.size else -1
        )
        self._fields: OrderedDict[tuple[float, float], DistanceField] = OrderedDict()

    @property
    def components(self) -> np.ndarray:
        """int32 [my, mx] component label per cell (-1 blocked)."""
        return self.labels

    def is_free(self, x: float, y: float) -> bool:
        """True if the agent fits at (x, y) (exact disc test, the one the dynamics use)."""
        return not disc_hits(
            self.scene.occupied, self.scene.cell, float(x), float(y), self.agent_radius
        )

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the nav cell containing (x, y)."""
        return math.floor(y / self.cell), math.floor(x / self.cell)

    def component_at(self, x: float, y: float) -> int:
        """Component label at (x, y) (-1 if blocked or outside)."""
        i, j = self.cell_of(x, y)
        if not (0 <= i < self.labels.shape[0] and 0 <= j < self.labels.shape[1]):
            return -1
        return int(self.labels[i, j])

    def standable_points(self) -> np.ndarray:
        """float64 [N, 2]: centres (x, y) of the free cells of the largest component whose 3x3
        neighbourhood is free too (places to put a view or a goal)."""
        f = self.free & (self.labels == self.largest_component)
        ok = f.copy()
        ok[1:-1, 1:-1] &= f[:-2, 1:-1] & f[2:, 1:-1] & f[1:-1, :-2] & f[1:-1, 2:]
        ok[0, :] = ok[-1, :] = ok[:, 0] = ok[:, -1] = False
        ij = np.argwhere(ok)
        return np.stack([(ij[:, 1] + 0.5) * self.cell, (ij[:, 0] + 0.5) * self.cell], 1)

    def cell_center(self, i: int, j: int) -> tuple[float, float]:
        """Centre (x, y) of nav cell (row i, col j)."""
        return ((j + 0.5) * self.cell, (i + 0.5) * self.cell)

    def distance_field(self, goal_xy: tuple[float, float]) -> DistanceField:
        """Geodesic field to `goal_xy` (LRU-cached per exact goal point)."""
        key = (float(goal_xy[0]), float(goal_xy[1]))
        field = self._fields.get(key)
        if field is None:
            field = DistanceField(self, key)
            self._fields[key] = field
            if len(self._fields) > _FIELD_CACHE:
                self._fields.popitem(last=False)
        else:
            self._fields.move_to_end(key)
        return field

    def geodesic_distance(self, a_xy: tuple[float, float], b_xy: tuple[float, float]) -> float:
        """Geodesic distance from a to b (inf if not connected)."""
        return self.distance_field(b_xy).distance(*a_xy)

    def shortest_path(
        self, start_xy: tuple[float, float], field: DistanceField
    ) -> list[tuple[float, float]]:
        """Polyline from `start_xy` to the field's goal ([] if unreachable)."""
        return field.shortest_path(start_xy)


@numba.njit(cache=True)
def _best_heading(
    occ, scene_cell, radius, g, parent, goal, gx, gy, cell, x, y, cur, turn_cost, xs, ys, out
):
    """(best heading, its score, distance now) over one forward step in each of the 12 headings."""
    xs[0], ys[0] = x, y
    for h in range(NUM_HEADINGS):
        xs[h + 1] = x + FORWARD_STEP * COS[h]
        ys[h + 1] = y + FORWARD_STEP * SIN[h]
    _query(g, parent, goal, gx, gy, cell, xs, ys, out)
    d0 = out[0]
    best_h, best_s = -1, np.inf
    for h in range(NUM_HEADINGS):
        d1 = out[h + 1]
        if not d1 < d0 - 1e-6:
            continue
        turns = (h - cur) % NUM_HEADINGS
        turns = min(turns, NUM_HEADINGS - turns)
        s = d1 + turn_cost * turns
        if s < best_s and not move_blocked(occ, scene_cell, x, y, xs[h + 1], ys[h + 1], radius):
            best_h, best_s = h, s
    return best_h, best_s, d0


class ShortestPathFollower:
    """Greedy geodesic expert: walk the distance field, face the goal heading, then STOP."""

    def __init__(
        self,
        nav: NavGrid,
        goal_xy: tuple[float, float],
        goal_heading_rad: float,
        stop_radius: float = 0.25,
        turn_cost: float = 0.01,
        field: DistanceField | None = None,
    ) -> None:
        self.nav = nav
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.goal_heading_index = heading_index(goal_heading_rad)
        self.stop_radius = float(stop_radius)
        # A turn costs a little so the expert does not zig-zag between two equally good headings.
        self.turn_cost = float(turn_cost)
        self.field = field if field is not None else nav.distance_field(self.goal)
        self._xs, self._ys, self._out = (
            np.zeros(NUM_HEADINGS + 1),
            np.zeros(NUM_HEADINGS + 1),
            np.zeros(NUM_HEADINGS + 1),
        )
        self._arrived = False

    def reset(self) -> None:
        """Forget that the goal was reached (for a new episode with the same goal)."""
        self._arrived = False

    def _turn_towards(self, cur: int, target: int) -> int:
        diff = (target - cur) % NUM_HEADINGS
        if diff == 0:
            return STOP
        return TURN_LEFT if diff <= NUM_HEADINGS // 2 else TURN_RIGHT

    def next_action(self, state: AgentState) -> int:
        """The expert's action at `state`."""
        cur = state.heading_index % NUM_HEADINGS
        if not self._arrived:
            f, nav, scene = self.field, self.nav, self.nav.scene
            h, _score, d0 = _best_heading(
                scene.occupied, scene.cell, nav.agent_radius, f.g, f.parent, f._goal_idx, f.goal[0], f.goal[1],
                nav.cell, state.x, state.y, cur, self.turn_cost, self._xs, self._ys, self._out,
            )  # fmt: skip
            if d0 > self.stop_radius:
                if h < 0:
                    h = self._two_step(state, d0)
                if h >= 0:
                    return MOVE_FORWARD if h == cur else self._turn_towards(cur, h)
            # At the goal (or stuck with no improving move): finish with the goal heading.
            self._arrived = True
        return self._turn_towards(cur, self.goal_heading_index)

    def _two_step(self, state: AgentState, d0: float) -> int:
        """First heading of the best two-step move that gets closer (escapes lattice dead ends)."""
        scene, r = self.nav.scene, self.nav.agent_radius
        best, best_h = d0 - 1e-6, -1
        for h1 in range(NUM_HEADINGS):
            x1, y1 = state.x + FORWARD_STEP * COS[h1], state.y + FORWARD_STEP * SIN[h1]
            if move_blocked(scene.occupied, scene.cell, state.x, state.y, x1, y1, r):
                continue
            for h2 in range(NUM_HEADINGS):
                x2, y2 = x1 + FORWARD_STEP * COS[h2], y1 + FORWARD_STEP * SIN[h2]
                d2 = self.field.distance(x2, y2)
                if d2 < best and not move_blocked(scene.occupied, scene.cell, x1, y1, x2, y2, r):
                    best, best_h = d2, h1
        return best_h
