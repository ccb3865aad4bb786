"""Procedural GridHouse apartments: rooms, doors, corridors, furniture and wall pictures on a 10 cm grid.

A scene is a rectangular footprint split into rooms by binary space partitioning (optionally with a
corridor strip), connected by door openings (a spanning tree plus a few extra doors for loops).
Everything lives on one grid of `CELL`-sized square cells: full-height walls, low furniture blocks
(with a height per cell) and free floor. Rendering, collision and navigation all read that grid, so
they can never disagree about where an obstacle is. Randomness comes only from
`numpy.random.default_rng(seed)`, so the same seed gives the same scene bit for bit.

Design decisions: door openings are full height; furniture either touches a wall or keeps at least
`furniture_gap` metres from every other obstacle, so there are no slots the agent could squeeze
into but not navigate; pictures hang on one face of a wall cell (index 0..3 = the -x, +x, -y, +y
face), so the two sides of a wall can show different things.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field

import numpy as np

from ignav.errors import IgnavError

CELL = 0.1  # metres per grid cell (walls are one cell thick)
WALL_HEIGHT = 2.5
FREE, WALL, FURNITURE = 0, 1, 2
NUM_WALL_TEXTURES = 6
NUM_FLOOR_TEXTURES = 4
NUM_PICTURE_PATTERNS = 5
CEILING_COLOURS = (0.8, 0.97)  # range of each ceiling colour channel, in [0, 1]
SCENE_PREFIX = "gridhouse/"
_SCENE_ID = re.compile(r"^gridhouse/(\d{1,18})$")


@dataclass(frozen=True)
class SceneConfig:
    """Sizes and densities of generated apartments.

    Args:
        min_size: smallest footprint side (m).
        max_size: largest footprint side (m).
        min_rooms: fewest rooms (a corridor does not count).
        max_rooms: most rooms.
        min_room_size: smallest room side (m).
        corridor_prob: chance of a corridor strip between the first two halves.
        corridor_width: corridor width range (m).
        door_width: door opening width range (m).
        extra_door_prob: chance of each extra door between adjacent rooms (makes loops).
        furniture_per_room: inclusive range of furniture blocks per room.
        furniture_size: side length range of a block (m).
        furniture_height: height range of a block (m), below the 1.25 m camera.
        furniture_gap: smallest gap between a block and any other obstacle it does not touch (m).
        door_clearance: furniture keeps this far from door openings (m).
        pictures_per_room: inclusive range of wall pictures per room.
    """

    min_size: float = 10.0
    max_size: float = 16.0
    min_rooms: int = 3
    max_rooms: int = 8
    min_room_size: float = 2.5
    corridor_prob: float = 0.5
    corridor_width: tuple[float, float] = (1.2, 1.6)
    door_width: tuple[float, float] = (0.9, 1.2)
    extra_door_prob: float = 0.3
    furniture_per_room: tuple[int, int] = (0, 3)
    furniture_size: tuple[float, float] = (0.4, 1.2)
    furniture_height: tuple[float, float] = (0.4, 0.9)
    furniture_gap: float = 0.8
    door_clearance: float = 1.0
    pictures_per_room: tuple[int, int] = (1, 3)

    def __post_init__(self) -> None:
        if not 3.0 <= self.min_size <= self.max_size <= 40.0:
            raise IgnavError(
                f"scene sizes must satisfy 3 <= min_size <= max_size <= 40 m, got "
                f"{self.min_size}..{self.max_size}"
            )
        if not 1 <= self.min_rooms <= self.max_rooms <= 16:
            raise IgnavError(
                f"room counts must satisfy 1 <= min <= max <= 16, got {self.min_rooms}..{self.max_rooms}"
            )
        if self.min_room_size < 1.5:
            raise IgnavError(f"min_room_size must be >= 1.5 m, got {self.min_room_size}")
        lo, hi = self.furniture_height
        if not 0.0 < lo <= hi < 1.25:
            raise IgnavError(
                f"furniture_height must lie in (0, 1.25) m (below the camera), got {lo}..{hi}"
            )
        if self.door_width[0] < 0.5:
            raise IgnavError(
                f"doors narrower than 0.5 m cannot be passed, got {self.door_width[0]}"
            )


@dataclass(frozen=True)
class Room:
    """An axis-aligned room: interior cells [x0, x1) x [y0, y1) and its kind ("room" or "corridor")."""

    x0: int
    y0: int
    x1: int
    y1: int
    kind: str = "room"


@dataclass(frozen=True, eq=False)
class Scene:
    """A GridHouse scene: the cell grid plus per-room, per-furniture and per-picture appearance tables."""

    seed: int
    scene_id: str
    kind: np.ndarray  # uint8 [ny, nx]: FREE, WALL or FURNITURE
    height: np.ndarray  # float32 [ny, nx]: 0 floor, block height, WALL_HEIGHT for walls
    room: np.ndarray  # int16 [ny, nx]: room index of floor/furniture cells, -1 for walls
    furniture: np.ndarray  # int16 [ny, nx]: furniture index, -1 elsewhere
    picture: np.ndarray  # int16 [ny, nx, 4]: picture index per cell face (-x, +x, -y, +y), -1 none
    rooms: tuple[Room, ...]
    wall_tex: np.ndarray  # int32 [R]
    wall_col: np.ndarray  # float32 [R, 2, 3] base and pattern colour in [0, 1]
    floor_tex: np.ndarray  # int32 [R]
    floor_col: np.ndarray  # float32 [R, 2, 3]
    ceil_col: np.ndarray  # float32 [R, 3]
    furn_col: np.ndarray  # float32 [F, 3]
    pic_u0: np.ndarray  # float32 [P] start of the picture along its wall (m)
    pic_len: np.ndarray  # float32 [P] width (m)
    pic_z0: np.ndarray  # float32 [P] bottom height (m)
    pic_z1: np.ndarray  # float32 [P] top height (m)
    pic_pattern: np.ndarray  # int32 [P]
    pic_col: np.ndarray  # float32 [P, 3, 3] frame, background, motif colours
    boxes: tuple[
        tuple[float, float, float, float, float], ...
    ]  # (x0, y0, x1, y1, height) in metres
    doors: tuple[tuple[float, float, float, float], ...]  # door openings (x0, y0, x1, y1) in metres
    cell: float = CELL
    occupied: np.ndarray = field(
        init=False, repr=False
    )  # uint8 [ny, nx], 1 where the agent cannot be

    def __post_init__(self) -> None:
        object.__setattr__(self, "occupied", (self.kind != FREE).astype(np.uint8))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the grid in metres."""
        ny, nx = self.kind.shape
        return (0.0, 0.0, nx * self.cell, ny * self.cell)

    def room_at(self, x: float, y: float) -> int:
        """Room index at a point (-1 on walls or outside)."""
        return int(self.rooms_at(np.array([x]), np.array([y]))[0])

    def rooms_at(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Room index at each point (x[k], y[k]), int [N] (-1 on walls or outside)."""
        i = np.floor(np.asarray(ys, np.float64) / self.cell).astype(np.int64)
        j = np.floor(np.asarray(xs, np.float64) / self.cell).astype(np.int64)
        ny, nx = self.kind.shape
        inside = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        out = np.full(i.shape, -1, np.int64)
        out[inside] = self.room[i[inside], j[inside]]
        return out

    def fingerprint(self) -> str:
        """SHA-256 over every array of the scene (equal scenes have equal fingerprints)."""
        h = hashlib.sha256()
        for name in [
            "kind",
            "height",
            "room",
            "furniture",
            "picture",
            "wall_tex",
            "wall_col",
            "floor_tex",
            "floor_col",
            "ceil_col",
            "furn_col",
            "pic_u0",
            "pic_len",
            "pic_z0",
            "pic_z1",
            "pic_pattern",
            "pic_col",
        ]:
            arr = np.ascontiguousarray(getattr(self, name))
            h.update(
                name.encode() + str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes()
            )
        h.update(repr((self.rooms, self.boxes, self.doors)).encode())
        return h.hexdigest()


def scene_config(sim: dict) -> SceneConfig | None:
    """SceneConfig from the optional `sim.scene` overrides (None = the simulator defaults)."""
    fields = sim.get("scene") or {}
    if not fields:
        return None
    try:  # tuple fields come from YAML as lists; the dataclass is frozen and hashed by the sim
        return SceneConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
    except TypeError as err:
        raise IgnavError(f"sim.scene: {err}") from None


def scene_id_of(seed: int) -> str:
    """The scene id of a generated scene ("gridhouse/<seed>")."""
    return f"{SCENE_PREFIX}{int(seed)}"


def parse_scene_id(scene_id: str) -> int:
    """The seed in a "gridhouse/<seed>" id; IgnavError for anything else."""
    match = _SCENE_ID.match(str(scene_id))
    if match is None:
        raise IgnavError(
            f"unknown scene id {scene_id!r}: GridHouse scene ids look like 'gridhouse/<seed>' "
            "(episodes of other simulators cannot be replayed here)"
        )
    return int(match.group(1))


def scene_from_id(scene_id: str, cfg: SceneConfig | None = None) -> Scene:
    """Build the scene named by a "gridhouse/<seed>" id."""
    return make_scene(parse_scene_id(scene_id), cfg)


def make_scene(seed: int, cfg: SceneConfig | None = None) -> Scene:
    """Generate the apartment for `seed` (deterministic, bit for bit)."""
    cfg = cfg or SceneConfig()
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise IgnavError(f"scene seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    rng = np.random.default_rng([seed, 0x6E61])  # a fixed second word separates scene streams
    nx = _cells(rng.uniform(cfg.min_size, cfg.max_size))
    ny = _cells(rng.uniform(cfg.min_size, cfg.max_size))
    kind = np.full((ny, nx), WALL, np.uint8)
    rooms = _partition(rng, cfg, nx, ny)
    room = np.full((ny, nx), -1, np.int16)
    for r, rm in enumerate(rooms):
        kind[rm.y0 : rm.y1, rm.x0 : rm.x1] = FREE
        room[rm.y0 : rm.y1, rm.x0 : rm.x1] = r
    doors, door_cells = _place_doors(rng, cfg, rooms, kind, room)
    height = np.where(kind == WALL, WALL_HEIGHT, 0.0).astype(np.float32)
    furniture = np.full((ny, nx), -1, np.int16)
    boxes = _place_furniture(rng, cfg, rooms, kind, height, furniture, door_cells)
    picture = np.full((ny, nx, 4), -1, np.int16)
    pics = _place_pictures(rng, cfg, rooms, kind, picture)
    palette = _palette(rng, len(rooms), len(boxes))
    return _assemble(
        seed,
        scene_id_of(seed),
        kind,
        height,
        room,
        furniture,
        picture,
        rooms,
        boxes,
        doors,
        pics,
        palette,
    )


def custom_scene(
    width: float,
    depth: float,
    boxes: tuple | list = (),
    walls: tuple | list = (),
    pictures: tuple | list = (),
    name: str = "custom",
) -> Scene:
    """A one-room scene with given furniture boxes and wall blocks, for tests and figures.

    Args:
        width: interior size along x (m); an outer wall cell is added on each side.
        depth: interior size along y (m).
        boxes: furniture (x0, y0, x1, y1, height) in metres.
        walls: full-height wall blocks (x0, y0, x1, y1) in metres.
        pictures: (wall cell x, wall cell y, face, colour rgb) one-cell pictures.
        name: used in the scene id "custom/<name>" (such scenes cannot be loaded by id).
    """
    nx, ny = _cells(width) + 2, _cells(depth) + 2
    kind = np.full((ny, nx), WALL, np.uint8)
    kind[1:-1, 1:-1] = FREE
    room = np.where(kind == FREE, 0, -1).astype(np.int16)
    height = np.where(kind == WALL, WALL_HEIGHT, 0.0).astype(np.float32)
    furniture = np.full((ny, nx), -1, np.int16)
    for x0, y0, x1, y1 in walls:
        sl = _metre_slice(x0, y0, x1, y1)
        kind[sl], height[sl], room[sl] = WALL, WALL_HEIGHT, -1
    for f, (x0, y0, x1, y1, h) in enumerate(boxes):
        sl = _metre_slice(x0, y0, x1, y1)
        kind[sl], height[sl], furniture[sl] = FURNITURE, h, f
    picture = np.full((ny, nx, 4), -1, np.int16)
    pics = []
    for p, (cx, cy, face, colour) in enumerate(pictures):
        picture[cy, cx, face] = p
        u0 = (cy if face < 2 else cx) * CELL
        pics.append((u0, CELL, 0.3, 2.2, 0, (colour, colour, colour)))
    rng = np.random.default_rng(0)
    palette = _palette(rng, 1, len(boxes))
    boxes_m = tuple(
        (float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(b[4])) for b in boxes
    )
    rooms = (Room(1, 1, nx - 1, ny - 1),)
    return _assemble(
        0,
        f"custom/{name}",
        kind,
        height,
        room,
        furniture,
        picture,
        rooms,
        boxes_m,
        (),
        pics,
        palette,
    )


def _cells(metres: float) -> int:
    return round(metres / CELL)


def _metres(*cells: int) -> tuple[float, ...]:
    """Cell indices to metres, rounded so that 97 cells read 9.7 m rather than 9.700000000000001."""
    return tuple(round(c * CELL, 6) for c in cells)


def _metre_slice(x0: float, y0: float, x1: float, y1: float) -> tuple[slice, slice]:
    return (slice(_cells(y0), _cells(y1)), slice(_cells(x0), _cells(x1)))


def _partition(rng: np.random.Generator, cfg: SceneConfig, nx: int, ny: int) -> list[Room]:
    """Split the interior into rooms by BSP; walls are the one-cell lines between them."""
    min_cells = _cells(cfg.min_room_size)
    target = int(rng.integers(cfg.min_rooms, cfg.max_rooms + 1))
    rooms = [Room(1, 1, nx - 1, ny - 1)]
    if rng.random() < cfg.corridor_prob:
        corridor = _split_corridor(rng, cfg, rooms[0], min_cells)
        if corridor is not None:
            rooms = corridor
    while sum(r.kind == "room" for r in rooms) < target:
        splittable = [
            i
            for i, r in enumerate(rooms)
            if r.kind == "room" and max(r.x1 - r.x0, r.y1 - r.y0) >= 2 * min_cells + 1
        ]
        if not splittable:
            break
        # Split the largest room so sizes stay balanced; ties resolve by order (deterministic).
        i = max(splittable, key=lambda k: (rooms[k].x1 - rooms[k].x0) * (rooms[k].y1 - rooms[k].y0))
        r = rooms.pop(i)
        along_x = (r.x1 - r.x0) >= (r.y1 - r.y0)
        lo, hi = (r.x0, r.x1) if along_x else (r.y0, r.y1)
        cut = int(rng.integers(lo + min_cells, hi - min_cells))  # the wall line's cell index
        if along_x:
            rooms += [Room(r.x0, r.y0, cut, r.y1), Room(cut + 1, r.y0, r.x1, r.y1)]
        else:
            rooms += [Room(r.x0, r.y0, r.x1, cut), Room(r.x0, cut + 1, r.x1, r.y1)]
    return rooms


def _split_corridor(
    rng: np.random.Generator, cfg: SceneConfig, r: Room, min_cells: int
) -> list[Room] | None:
    width = _cells(rng.uniform(*cfg.corridor_width))
    along_x = (r.x1 - r.x0) >= (r.y1 - r.y0)
    lo, hi = (r.x0, r.x1) if along_x else (r.y0, r.y1)
    if hi - lo < 2 * min_cells + width + 2:
        return None
    a = int(rng.integers(lo + min_cells, hi - min_cells - width - 1))  # first wall line
    b = a + 1 + width  # second wall line
    if along_x:
        return [
            Room(r.x0, r.y0, a, r.y1),
            Room(a + 1, r.y0, b, r.y1, "corridor"),
            Room(b + 1, r.y0, r.x1, r.y1),
        ]
    return [
        Room(r.x0, r.y0, r.x1, a),
        Room(r.x0, a + 1, r.x1, b, "corridor"),
        Room(r.x0, b + 1, r.x1, r.y1),
    ]


def _shared_walls(rooms: list[Room], min_len: int) -> list[tuple[int, int, bool, int, int, int]]:
    """Pairs of rooms separated by one wall line: (a, b, wall_is_vertical, line, lo, hi)."""
    pairs = []
    for a in range(len(rooms)):
        for b in range(len(rooms)):
            ra, rb = rooms[a], rooms[b]
            if ra.x1 + 1 == rb.x0:  # vertical wall at x = ra.x1
                lo, hi = max(ra.y0, rb.y0), min(ra.y1, rb.y1)
                if hi - lo >= min_len:
                    pairs.append((a, b, True, ra.x1, lo, hi))
            if ra.y1 + 1 == rb.y0:  # horizontal wall at y = ra.y1
                lo, hi = max(ra.x0, rb.x0), min(ra.x1, rb.x1)
                if hi - lo >= min_len:
                    pairs.append((a, b, False, ra.y1, lo, hi))
    return pairs


def _place_doors(rng, cfg, rooms, kind, room):
    """Carve door openings: a random spanning tree over adjacent rooms plus optional extra doors."""
    margin = 2  # keep doors off room corners
    max_w = _cells(cfg.door_width[1])
    pairs = _shared_walls(rooms, _cells(cfg.door_width[0]) + 2 * margin)
    order = rng.permutation(len(pairs))
    parent = list(range(len(rooms)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    chosen, extra = [], []
    # Corridor edges first so that a corridor actually serves as the hallway.
    order = sorted(
        order,
        key=lambda k: 0 if "corridor" in (rooms[pairs[k][0]].kind, rooms[pairs[k][1]].kind) else 1,
    )
    for k in order:
        a, b = pairs[k][0], pairs[k][1]
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[ra] = rb
            chosen.append(k)
        else:
            extra.append(k)
    for k in extra:
        if rng.random() < cfg.extra_door_prob:
            chosen.append(k)
    doors, door_cells = [], []
    for k in chosen:
        a, _b, vertical, line, lo, hi = pairs[k]
        w = min(int(rng.integers(_cells(cfg.door_width[0]), max_w + 1)), hi - lo - 2 * margin)
        start = int(rng.integers(lo + margin, hi - margin - w + 1))
        if vertical:
            kind[start : start + w, line] = FREE
            room[start : start + w, line] = a
            doors.append(_metres(line, start, line + 1, start + w))
            door_cells += [(line, y) for y in range(start, start + w)]
        else:
            kind[line, start : start + w] = FREE
            room[line, start : start + w] = a
            doors.append(_metres(start, line, start + w, line + 1))
            door_cells += [(x, line) for x in range(start, start + w)]
    return tuple(doors), door_cells


def _place_furniture(rng, cfg, rooms, kind, height, furniture, door_cells):
    """Drop low blocks that touch a wall or keep `furniture_gap` from everything, away from doors."""
    ny, nx = kind.shape
    keepout = np.zeros((ny, nx), bool)
    clear = _cells(cfg.door_clearance)
    for x, y in door_cells:
        keepout[max(0, y - clear) : y + clear + 1, max(0, x - clear) : x + clear + 1] = True
    gap = _cells(cfg.furniture_gap)
    placed: list[tuple[int, int, int, int]] = []
    boxes = []
    smin, smax = _cells(cfg.furniture_size[0]), _cells(cfg.furniture_size[1])
    for r in rooms:
        if r.kind != "room":
            continue
        for _ in range(int(rng.integers(cfg.furniture_per_room[0], cfg.furniture_per_room[1] + 1))):
            for _try in range(20):
                w, d = int(rng.integers(smin, smax + 1)), int(rng.integers(smin, smax + 1))
                if w > r.x1 - r.x0 - gap or d > r.y1 - r.y0 - gap:
                    continue
                # Snap to a wall in each axis with probability 1/3 each side, else float inside.
                x0 = _snap(rng, r.x0, r.x1, w, gap)
                y0 = _snap(rng, r.y0, r.y1, d, gap)
                if x0 is None or y0 is None:
                    continue
                x1, y1 = x0 + w, y0 + d
                if keepout[y0:y1, x0:x1].any():
                    continue
                if any(
                    x0 < bx1 + gap and bx0 < x1 + gap and y0 < by1 + gap and by0 < y1 + gap
                    for bx0, by0, bx1, by1 in placed
                ):
                    continue
                f = len(boxes)
                h = round(float(rng.uniform(*cfg.furniture_height)), 3)
                kind[y0:y1, x0:x1] = FURNITURE
                height[y0:y1, x0:x1] = h
                furniture[y0:y1, x0:x1] = f
                placed.append((x0, y0, x1, y1))
                boxes.append((*_metres(x0, y0, x1, y1), h))
                break
    return tuple(boxes)


def _snap(rng, lo: int, hi: int, size: int, gap: int) -> int | None:
    """A start cell for a block of `size` in [lo, hi): flush with a wall or at least `gap` away."""
    choice = int(rng.integers(0, 3))
    if choice == 0:
        return lo
    if choice == 1:
        return hi - size
    if hi - lo - size - 2 * gap < 0:
        return None
    return int(rng.integers(lo + gap, hi - size - gap + 1))


def _place_pictures(rng, cfg, rooms, kind, picture):
    """Hang coloured pictures on the room-facing faces of wall cells (never across a door)."""
    pics = []
    for r in rooms:
        n = int(rng.integers(cfg.pictures_per_room[0], cfg.pictures_per_room[1] + 1))
        for _ in range(n):
            for _try in range(10):
                side = int(rng.integers(0, 4))
                length = int(rng.integers(5, 13))
                # Wall line outside the room on `side`, and the face of those wall cells facing in.
                if side in (0, 1):  # west / east wall, runs along y
                    line, lo, hi = (r.x0 - 1, r.y0, r.y1) if side == 0 else (r.x1, r.y0, r.y1)
                    face = 1 if side == 0 else 0
                else:
                    line, lo, hi = (r.y0 - 1, r.x0, r.x1) if side == 2 else (r.y1, r.x0, r.x1)
                    face = 3 if side == 2 else 2
                if hi - lo < length + 2:
                    continue
                start = int(rng.integers(lo + 1, hi - length))
                cells = [(line, k) if side < 2 else (k, line) for k in range(start, start + length)]
                # (x, y) for side<2 is (line, k); all must be wall and free of other pictures.
                if not all(kind[y, x] == WALL and picture[y, x, face] < 0 for x, y in cells):
                    continue
                p = len(pics)
                for x, y in cells:
                    picture[y, x, face] = p
                z0 = round(float(rng.uniform(0.9, 1.4)), 3)
                z1 = round(z0 + float(rng.uniform(0.4, 0.9)), 3)
                pattern = int(rng.integers(0, NUM_PICTURE_PATTERNS))
                cols = tuple(tuple(float(v) for v in _vivid(rng)) for _ in range(3))
                pics.append((start * CELL, length * CELL, z0, z1, pattern, cols))
                break
    return pics


def _vivid(rng: np.random.Generator) -> np.ndarray:
    """A saturated random colour (one channel high, one low) so pictures stand out."""
    c = rng.uniform(0.0, 1.0, 3)
    order = rng.permutation(3)
    c[order[0]] = rng.uniform(0.75, 1.0)
    c[order[1]] = rng.uniform(0.0, 0.25)
    return c


def _palette(rng: np.random.Generator, n_rooms: int, n_boxes: int) -> dict:
    wall_base = rng.uniform(0.45, 0.95, (n_rooms, 3))
    wall_pat = np.clip(wall_base * rng.uniform(0.55, 0.8, (n_rooms, 1)), 0, 1)
    floor_base = rng.uniform(0.2, 0.7, (n_rooms, 3))
    floor_pat = np.clip(floor_base * rng.uniform(0.5, 0.8, (n_rooms, 1)), 0, 1)
    return {
        "wall_tex": rng.integers(0, NUM_WALL_TEXTURES, n_rooms).astype(np.int32),
        "wall_col": np.stack([wall_base, wall_pat], 1).astype(np.float32),
        "floor_tex": rng.integers(0, NUM_FLOOR_TEXTURES, n_rooms).astype(np.int32),
        "floor_col": np.stack([floor_base, floor_pat], 1).astype(np.float32),
        "ceil_col": rng.uniform(*CEILING_COLOURS, (n_rooms, 3)).astype(np.float32),
        "furn_col": rng.uniform(0.15, 0.85, (max(n_boxes, 1), 3)).astype(np.float32),
    }


def _assemble(
    seed, scene_id, kind, height, room, furniture, picture, rooms, boxes, doors, pics, palette
) -> Scene:
    n = max(len(pics), 1)  # numba wants non-empty tables
    pic_col = np.zeros((n, 3, 3), np.float32)
    u0, length, z0, z1 = (np.zeros(n, np.float32) for _ in range(4))
    pattern = np.zeros(n, np.int32)
    for p, (a, b, c, d, e, cols) in enumerate(pics):
        u0[p], length[p], z0[p], z1[p], pattern[p] = a, b, c, d, e
        pic_col[p] = np.asarray(cols, np.float32)
    return Scene(
        seed=seed,
        scene_id=scene_id,
        kind=kind,
        height=height,
        room=room,
        furniture=furniture,
        picture=picture,
        rooms=tuple(rooms),
        pic_u0=u0,
        pic_len=length,
        pic_z0=z0,
        pic_z1=z1,
        pic_pattern=pattern,
        pic_col=pic_col,
        boxes=tuple(boxes),
        doors=tuple(doors),
        **palette,
    )
