"""Episodes: start/goal sampling with straight/curved x easy/medium/hard quotas, and Habitat json.gz I/O.

Sampling picks a goal cell, computes its distance field once, and then draws many start cells from
the goal's component against that one field (fields are the expensive part). Starts and goals are
centres of nav cells whose whole 3x3 neighbourhood is free, so the agent can stand and turn there.
Headings are indices of 30 degrees. When a pair is geometrically straight and a straight quota is
open, the goal heading is drawn within one step (30 degrees) of the start heading, since a uniformly
random goal heading would make straight episodes rare; the label is always recomputed by `label()`.

Habitat's format is 3D with y up and the agent looking along -z. We map the scene plane (x, y) to
Habitat (x, 0, -y) and heading theta to a rotation about +y by theta - pi/2, so that Habitat's
forward vector (-sin phi, 0, -cos phi) is our (cos theta, sin theta). Loading snaps rotations back to
heading indices, so a save/load round trip is exact.

Files load with habitat-lab's own classes (`PointNavDatasetV1.from_json` builds `NavigationEpisode(**e)`
and `NavigationGoal(**g)`, which accept only Habitat's fields): a goal holds just `position` and
`radius`, and what Habitat has no field for (the goal heading that makes goal images reproducible,
distances, labels) lives in the episode's free-form `info` dict. Older ignav files, which kept the goal
heading as `goals[0].rotation`, still load.
"""

from __future__ import annotations

import gzip
import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ignav.errors import IgnavError
from ignav.io import atomic_file
from ignav.sim.agent import NUM_HEADINGS, TURN_ANGLE, heading_index, heading_rad
from ignav.sim.scenes import Scene, parse_scene_id
from ignav.task import DIFFICULTIES, PATH_TYPES


@dataclass(frozen=True)
class EpisodeConfig:
    """Labelling thresholds and sampling budget.

    Args:
        straight_ratio: straight needs geodesic / euclidean below this.
        straight_heading_deg: straight needs the start/goal heading difference below this.
        ranges: geodesic range (m) of each difficulty, [lo, hi).
        max_goals: distance fields tried before a quota is declared impossible.
        starts_per_goal: start candidates drawn against each goal field.
        episodes_per_goal: most episodes kept per goal (spreads episodes over the scene).
        goal_radius: the success radius written to Habitat's goals[].radius.
    """

    straight_ratio: float = 1.2
    straight_heading_deg: float = 45.0
    ranges: tuple[tuple[str, float, float], ...] = (
        ("easy", 1.5, 3.0),
        ("medium", 3.0, 5.0),
        ("hard", 5.0, 10.0),
    )
    max_goals: int = 300
    starts_per_goal: int = 256
    episodes_per_goal: int = 3
    goal_radius: float = 1.0


@dataclass(frozen=True)
class Episode:
    """One image-goal episode; positions in metres (x, y), headings in radians (multiples of 30 deg)."""

    episode_id: str
    scene_id: str
    start_position: tuple[float, float]
    start_heading: float
    goal_position: tuple[float, float]
    goal_heading: float
    geodesic_distance: float
    euclidean_distance: float
    path_type: str
    difficulty: str

    @property
    def category(self) -> tuple[str, str]:
        """(path_type, difficulty)."""
        return (self.path_type, self.difficulty)


def difficulty_of(geodesic: float, cfg: EpisodeConfig | None = None) -> str | None:
    """Difficulty name for a geodesic distance, None outside every range."""
    cfg = cfg or EpisodeConfig()
    for name, lo, hi in cfg.ranges:
        if lo <= geodesic < hi:
            return name
    return None


def heading_difference(a: float, b: float) -> float:
    """Absolute angle between two headings in radians, in [0, pi]."""
    d = (a - b) % (2 * math.pi)
    return min(d, 2 * math.pi - d)


def path_type_of(
    geodesic: float,
    euclidean: float,
    start_heading: float,
    goal_heading: float,
    cfg: EpisodeConfig | None = None,
) -> str:
    """ "straight" if geodesic/euclidean < ratio and the heading change < threshold, else "curved"."""
    cfg = cfg or EpisodeConfig()
    ratio = geodesic / euclidean if euclidean > 0 else math.inf
    turn = heading_difference(start_heading, goal_heading)
    straight = ratio < cfg.straight_ratio and turn < math.radians(cfg.straight_heading_deg)
    return "straight" if straight else "curved"


def label(
    geodesic: float,
    euclidean: float,
    start_heading: float,
    goal_heading: float,
    cfg: EpisodeConfig | None = None,
) -> tuple[str, str | None]:
    """(path_type, difficulty) of an episode."""
    return path_type_of(geodesic, euclidean, start_heading, goal_heading, cfg), difficulty_of(
        geodesic, cfg
    )


def _check_quotas(quotas: dict) -> dict[tuple[str, str], int]:
    out = {}
    for key, n in quotas.items():
        if not (
            isinstance(key, tuple)
            and len(key) == 2
            and key[0] in PATH_TYPES
            and key[1] in DIFFICULTIES
        ):
            raise IgnavError(
                f"unknown episode category {key!r}: expected (path_type, difficulty) with path_type in {PATH_TYPES} and difficulty in {DIFFICULTIES}"
            )
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise IgnavError(
                f"quota for {key[0]}/{key[1]} must be a non-negative integer, got {n!r}"
            )
        if n:
            out[key] = int(n)
    return out


def _stand_cells(nav) -> np.ndarray:
    """Flat indices of nav cells whose 3x3 neighbourhood is free (room to stand and turn)."""
    f = nav.free
    ok = f.copy()
    ok[1:-1, 1:-1] &= (
        f[:-2, 1:-1]
        & f[2:, 1:-1]
        & f[1:-1, :-2]
        & f[1:-1, 2:]
        & f[:-2, :-2]
        & f[:-2, 2:]
        & f[2:, :-2]
        & f[2:, 2:]
    )
    ok[0, :] = ok[-1, :] = ok[:, 0] = ok[:, -1] = False
    return np.flatnonzero(ok)


def sample_episodes(
    scene: Scene,
    nav,
    quotas: dict[tuple[str, str], int],
    seed: int,
    cfg: EpisodeConfig | None = None,
) -> list[Episode]:
    """Fill `quotas` {(path_type, difficulty): n} by rejection sampling; IgnavError if one is impossible."""
    cfg = cfg or EpisodeConfig()
    need = _check_quotas(quotas)
    rng = np.random.default_rng([int(seed), 0x6570])
    cells = _stand_cells(nav)
    mx = nav.free.shape[1]
    labels = nav.labels.reshape(-1)
    got: dict[tuple[str, str], list[Episode]] = {k: [] for k in need}
    # Diameter bound: no geodesic in a component exceeds twice the eccentricity of any of its points.
    comps = {int(c) for c in np.unique(labels[cells])}
    ecc: dict[int, float] = {}
    lo_needed = {d: lo for d, lo, _ in cfg.ranges}
    used_starts: set[int] = set()
    goals_tried = 0
    while (
        any(len(got[k]) < n for k, n in need.items()) and goals_tried < cfg.max_goals and cells.size
    ):
        goals_tried += 1
        gcell = int(cells[rng.integers(cells.size)])
        gxy = ((gcell % mx + 0.5) * nav.cell, (gcell // mx + 0.5) * nav.cell)
        field = nav.distance_field(gxy)
        comp = labels[gcell]
        same = cells[labels[cells] == comp]
        ecc[int(comp)] = min(ecc.get(int(comp), math.inf), field.max_distance())
        missing = [k for k, n in need.items() if len(got[k]) < n]
        if comps <= ecc.keys() and all(2 * max(ecc.values()) < lo_needed[d] for _, d in missing):
            break  # provably impossible: every remaining category needs longer paths than exist
        cand = same[rng.integers(same.size, size=min(cfg.starts_per_goal, same.size))]
        sx = (cand % mx + 0.5) * nav.cell
        sy = (cand // mx + 0.5) * nav.cell
        geo = field.distances(np.stack([sx, sy], 1))
        kept = 0
        for c, x, y, d in zip(cand.tolist(), sx.tolist(), sy.tolist(), geo.tolist(), strict=True):
            if kept >= cfg.episodes_per_goal:
                break
            diff = difficulty_of(d, cfg)
            if diff is None or c in used_starts:
                continue
            e = math.hypot(gxy[0] - x, gxy[1] - y)
            hs = int(rng.integers(NUM_HEADINGS))
            if d / e < cfg.straight_ratio and len(got.get(("straight", diff), [])) < need.get(
                ("straight", diff), 0
            ):
                hg = (hs + int(rng.integers(-1, 2))) % NUM_HEADINGS
            else:
                hg = int(rng.integers(NUM_HEADINGS))
            sh, gh = heading_rad(hs), heading_rad(hg)
            key = (path_type_of(d, e, sh, gh, cfg), diff)
            if len(got.get(key, [])) >= need.get(key, 0):
                continue
            got[key].append(
                Episode(
                    "",
                    scene.scene_id,
                    (float(x), float(y)),
                    sh,
                    gxy,
                    gh,
                    float(d),
                    float(e),
                    key[0],
                    key[1],
                )
            )
            used_starts.add(c)
            kept += 1
    short = {k: (len(got[k]), n) for k, n in need.items() if len(got[k]) < n}
    if short:
        what = ", ".join(f"{k[0]}/{k[1]}: {have} of {n}" for k, (have, n) in short.items())
        raise IgnavError(
            f"cannot fill episode quotas in {scene.scene_id} after {goals_tried} goals ({what}); "
            "lower these quotas or use larger scenes (SceneConfig.min_size/max_size)"
        )
    out = []
    for path_type in PATH_TYPES:  # fixed order, so ids do not depend on dict order
        for difficulty in DIFFICULTIES:
            for ep in got.get((path_type, difficulty), []):
                out.append(ep)
    return [_with_id(ep, f"{scene.scene_id.split('/')[-1]}-{i:05d}") for i, ep in enumerate(out)]


def _with_id(ep: Episode, episode_id: str) -> Episode:
    return Episode(
        episode_id, *[getattr(ep, f) for f in Episode.__dataclass_fields__ if f != "episode_id"]
    )


def _to_habitat_position(xy: tuple[float, float]) -> list[float]:
    return [float(xy[0]), 0.0, -float(xy[1])]


def _to_habitat_rotation(heading: float) -> list[float]:
    phi = heading - math.pi / 2
    return [0.0, math.sin(phi / 2), 0.0, math.cos(phi / 2)]


def episode_to_dict(ep: Episode, goal_radius: float = 1.0) -> dict:
    """Habitat-style dict of one episode."""
    return {
        "episode_id": ep.episode_id,
        "scene_id": ep.scene_id,
        "start_position": _to_habitat_position(ep.start_position),
        "start_rotation": _to_habitat_rotation(ep.start_heading),
        # habitat-lab's NavigationGoal takes only position and radius; the rest goes in `info`.
        "goals": [{"position": _to_habitat_position(ep.goal_position), "radius": goal_radius}],
        "info": {
            "goal_rotation": _to_habitat_rotation(ep.goal_heading),
            "geodesic_distance": ep.geodesic_distance,
            "euclidean_distance": ep.euclidean_distance,
            "path_type": ep.path_type,
            "difficulty": ep.difficulty,
        },
    }


def _vec(value, n: int, what: str) -> list[float]:
    if not (
        isinstance(value, list)
        and len(value) == n
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    ):
        raise IgnavError(f"{what} must be a list of {n} finite numbers, got {value!r}")
    return [float(v) for v in value]


def _from_habitat_rotation(q, what: str) -> float:
    x, y, z, w = _vec(q, 4, what)
    if abs(x) > 1e-6 or abs(z) > 1e-6 or abs(math.hypot(y, w) - 1.0) > 1e-4:
        raise IgnavError(f"{what} {q!r} is not a unit rotation about the vertical axis")
    try:
        return heading_rad(heading_index(2 * math.atan2(y, w) + math.pi / 2))
    except IgnavError as err:
        raise IgnavError(f"{what}: {err}") from None


def episode_from_dict(d: dict) -> Episode:
    """Parse one Habitat-style episode dict (IgnavError naming the bad field)."""
    if not isinstance(d, dict):
        raise IgnavError(f"an episode must be an object, got {type(d).__name__}")
    try:
        eid, sid = d["episode_id"], d["scene_id"]
        start, srot, goals, info = d["start_position"], d["start_rotation"], d["goals"], d["info"]
    except KeyError as err:
        raise IgnavError(f"episode is missing the field {err.args[0]!r}") from None
    eid = str(eid)
    parse_scene_id(sid)
    where = f"episode {eid!r}"
    if not (isinstance(goals, list) and goals and isinstance(goals[0], dict)):
        raise IgnavError(f"{where}: goals must be a non-empty list of objects")
    if not isinstance(info, dict):
        raise IgnavError(f"{where}: info must be an object")
    # The goal heading: info.goal_rotation, or goals[0].rotation in files of older ignav versions.
    grot_where = "info.goal_rotation" if "goal_rotation" in info else "goals[0].rotation"
    try:
        gpos = goals[0]["position"]
        grot = info["goal_rotation"] if "goal_rotation" in info else goals[0].get("rotation")
        if grot is None:
            raise KeyError("goal_rotation")  # the current name of the goal heading
        geo, euc, path_type, difficulty = (
            info[k] for k in ("geodesic_distance", "euclidean_distance", "path_type", "difficulty")
        )
    except KeyError as err:
        raise IgnavError(f"{where} is missing the field {err.args[0]!r}") from None
    sp = _vec(start, 3, f"{where}: start_position")
    gp = _vec(gpos, 3, f"{where}: goals[0].position")
    if path_type not in PATH_TYPES or difficulty not in DIFFICULTIES:
        raise IgnavError(
            f"{where}: path_type/difficulty {path_type!r}/{difficulty!r} not in {PATH_TYPES} x {DIFFICULTIES}"
        )
    geo, euc = _vec([geo, euc], 2, f"{where}: geodesic/euclidean distance")
    return Episode(
        episode_id=eid,
        scene_id=sid,
        start_position=(sp[0], -sp[2]),
        start_heading=_from_habitat_rotation(srot, f"{where}: start_rotation"),
        goal_position=(gp[0], -gp[2]),
        goal_heading=_from_habitat_rotation(grot, f"{where}: {grot_where}"),
        geodesic_distance=geo,
        euclidean_distance=euc,
        path_type=path_type,
        difficulty=difficulty,
    )


def save_episodes(
    path_json_gz: str | os.PathLike, episodes: list[Episode], goal_radius: float = 1.0
) -> None:
    """Write episodes as Habitat json.gz, atomically (a crash never leaves a partial file)."""
    data = {"episodes": [episode_to_dict(ep, goal_radius) for ep in episodes]}
    payload = json.dumps(data, separators=(",", ":")).encode()
    blob = gzip.compress(payload, mtime=0)  # no file name, no time: same episodes, same bytes
    with atomic_file(path_json_gz) as tmp:
        tmp.write_bytes(blob)


def load_episodes(path_json_gz: str | os.PathLike) -> list[Episode]:
    """Read a Habitat json.gz episode file written by `save_episodes` (IgnavError if malformed)."""
    try:
        with gzip.open(path_json_gz, "rb") as f:
            data = json.loads(f.read().decode())
    except FileNotFoundError:
        raise IgnavError(f"episode file {os.fspath(path_json_gz)!r} does not exist") from None
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise IgnavError(
            f"episode file {os.fspath(path_json_gz)!r} is not gzip-compressed JSON: {err}"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise IgnavError(f"episode file {os.fspath(path_json_gz)!r} has no 'episodes' list")
    try:
        return [episode_from_dict(d) for d in data["episodes"]]
    except IgnavError as err:
        raise IgnavError(f"episode file {os.fspath(path_json_gz)!r}: {err}") from None


__all__ = [
    "TURN_ANGLE",
    "Episode",
    "EpisodeConfig",
    "difficulty_of",
    "label",
    "load_episodes",
    "path_type_of",
    "sample_episodes",
    "save_episodes",
]
