"""(observation, goal) view pairs rendered on the fly in GridHouse, with the targets the simulator knows.

A `SceneBank` renders a fixed set of views in one scene: `places` goal views (random pose), and
per place a *twin* (within 0.5 m and 30 degrees of the goal: the same place, a STOP case and the
place-retrieval query), a *near* view (within 1.5 m, often turned towards the goal), a *mid* view
(1.5-4 m away) and a *random* view anywhere in the scene. Every (view, goal) pair of the bank gets
its targets: the goal's position in the observation's frame (dx forward, dy left, metres), its
bearing, the heading difference, the geodesic distance (NavGrid distance fields, one per goal), the
STOP target (geodesic distance <= the success radius) and whether the goal position is in view
(`ignav.sim.visibility.in_view`). Pairs are tagged near / same-room / other-room, and a batch draws
those categories in equal shares (`visible_share` > 0 draws that share of a batch from the pairs
whose goal is in view instead; off by default).

`PairSampler` keeps `slots` banks of train-range scenes and replaces one at a time, staggered, so
rendering is amortised over many steps. The bank content and every batch are pure functions of
(seed, step): a resumed run sees exactly the batches an uninterrupted one would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import SceneConfig, make_scene
from ignav.sim.visibility import bearing, in_view

ROLES = ("goal", "twin", "near", "mid", "random")
CATEGORIES = ("near", "same_room", "other_room")
TARGETS = ("dx", "dy", "bearing", "dheading", "geodesic", "stop", "visible")


@dataclass(frozen=True)
class PairConfig:
    """What a bank renders and how pairs are labelled."""

    image_size: int = 64
    places: int = 16
    success_radius: float = 1.0
    near_radius: float = 1.5  # pairs closer than this (geodesic) are "near"
    hfov_deg: float = 90.0
    camera_height: float = 1.25
    scene: SceneConfig | None = None


@dataclass
class Bank:
    """Rendered views of one scene and the targets of all its (view, goal) pairs."""

    scene_seed: int
    images: np.ndarray  # uint8 [V, S, S, 3]
    poses: np.ndarray  # float64 [V, 3] x, y, heading
    roles: np.ndarray  # int8 [V] index into ROLES
    place: np.ndarray  # int16 [V] the place each view was drawn around
    goals: np.ndarray  # int64 [G] view index of each place's goal view
    targets: dict[str, np.ndarray]  # each [V, G]
    category: np.ndarray  # int8 [V, G] index into CATEGORIES, -1 for a goal paired with itself


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return np.arctan2(np.sin(a), np.cos(a))


def _standable(nav: NavGrid) -> np.ndarray:
    """[N, 2] (x, y) centres of free nav cells in the largest component with a free 3x3 around."""
    points = nav.standable_points()
    if not len(points):
        raise IgnavError("scene has no free space to place views")
    return points


def _pick_near(
    rng: np.random.Generator, cells: np.ndarray, x: float, y: float, lo: float, hi: float
) -> np.ndarray:
    """A standable cell at Euclidean distance [lo, hi) from (x, y) (the closest ring that has one)."""
    d = np.hypot(cells[:, 0] - x, cells[:, 1] - y)
    for scale in (1.0, 1.5, 2.5, 100.0):
        idx = np.flatnonzero((d >= lo / scale) & (d < hi * scale))
        if len(idx):
            return cells[rng.choice(idx)]
    return cells[rng.integers(len(cells))]


def _view_poses(rng: np.random.Generator, cells: np.ndarray, places: int):
    """Poses [5*places, 3], role and place per view (goal, twin, near, mid, random per place)."""
    poses = []
    for _ in range(places):
        gx, gy = cells[rng.integers(len(cells))]
        gh = rng.uniform(-math.pi, math.pi)
        poses.append((gx, gy, gh))
        tx, ty = _pick_near(rng, cells, gx, gy, 0.0, 0.5)
        poses.append((tx, ty, gh + rng.uniform(-1, 1) * math.radians(30)))
        for lo, hi in ((0.0, 1.5), (1.5, 4.0)):  # near, mid
            x, y = _pick_near(rng, cells, gx, gy, lo, hi)
            if rng.random() < 0.6:  # turned roughly towards the goal: visible-goal cases
                h = math.atan2(gy - y, gx - x) + rng.uniform(-1, 1) * math.radians(60)
            else:
                h = rng.uniform(-math.pi, math.pi)
            poses.append((x, y, h))
        x, y = cells[rng.integers(len(cells))]
        poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    poses = np.array(poses, np.float64)
    poses[:, 2] = _wrap(poses[:, 2])
    roles = np.tile(np.arange(len(ROLES), dtype=np.int8), places)
    place = np.repeat(np.arange(places, dtype=np.int16), len(ROLES))
    return poses, roles, place


def build_bank(scene_seed: int, cfg: PairConfig, rng_seed: int) -> Bank:
    """Render the views of one scene and label every (view, goal) pair."""
    scene = make_scene(int(scene_seed), cfg.scene)
    nav = NavGrid(scene)
    rng = np.random.default_rng([int(rng_seed), int(scene_seed)])
    poses, roles, place = _view_poses(rng, _standable(nav), cfg.places)
    renderer = Renderer(
        scene, cfg.image_size, cfg.image_size, cfg.hfov_deg, camera_height=cfg.camera_height
    )
    images = np.stack([renderer.render(x, y, h) for x, y, h in poses])
    goals = np.flatnonzero(roles == ROLES.index("goal"))
    v, g = len(poses), len(goals)
    t = {name: np.zeros((v, g), np.float32) for name in TARGETS}
    rooms = scene.rooms_at(poses[:, 0], poses[:, 1])
    for k, gi in enumerate(goals):
        gx, gy, gh = poses[gi]
        # A field of its own (not the NavGrid's cache): banks are built once, fields not reused.
        geo = nav.distance_field((gx, gy)).distances(poses[:, :2])
        nav._fields.clear()
        ox, oy, oh = poses[:, 0], poses[:, 1], poses[:, 2]
        ex, ey = gx - ox, gy - oy
        t["dx"][:, k] = np.cos(oh) * ex + np.sin(oh) * ey
        t["dy"][:, k] = -np.sin(oh) * ex + np.cos(oh) * ey
        t["bearing"][:, k] = [bearing(x, y, h, gx, gy) for x, y, h in poses]
        t["dheading"][:, k] = _wrap(gh - oh)
        t["geodesic"][:, k] = geo
        t["visible"][:, k] = [
            in_view(scene, x, y, h, gx, gy, hfov_deg=cfg.hfov_deg) for x, y, h in poses
        ]
    if not np.isfinite(t["geodesic"]).all():  # views are all in the largest component
        raise IgnavError(f"scene {scene_seed}: a view pair has no path (internal error)")
    t["stop"] = (t["geodesic"] <= cfg.success_radius).astype(np.float32)
    same_room = rooms[:, None] == rooms[goals][None, :]
    category = np.where(
        t["geodesic"] < cfg.near_radius,
        CATEGORIES.index("near"),
        np.where(same_room, CATEGORIES.index("same_room"), CATEGORIES.index("other_room")),
    ).astype(np.int8)
    category[goals, np.arange(g)] = -1  # a goal view paired with itself: not a training pair
    return Bank(int(scene_seed), images, poses, roles, place, goals, t, category)


@dataclass
class Batch:
    """A training batch: unique images, and per pair the index of its observation and goal image."""

    images: np.ndarray  # uint8 [U, S, S, 3]
    obs: np.ndarray  # int64 [B] index into images
    goal: np.ndarray  # int64 [B]
    targets: dict[str, np.ndarray]  # each float32 [B]
    category: np.ndarray  # int8 [B]
    twin: np.ndarray  # int64 [R] image index of twin views, retrieval queries ...
    twin_goal: np.ndarray  # int64 [R] ... and of their own goal views (the positives)


def _draw(banks: list[Bank], rng: np.random.Generator, masks: list[np.ndarray], n: int):
    """`n` (bank, view, goal column) picks uniformly over the pairs where `masks[bank]` holds;
    over any pair when no bank has one."""
    pool = [(b, *np.nonzero(m)) for b, m in enumerate(masks)]
    sizes = np.array([len(p[1]) for p in pool])
    if not sizes.sum():
        pool = [(b, *np.nonzero(bank.category >= 0)) for b, bank in enumerate(banks)]
        sizes = np.array([len(p[1]) for p in pool])
    flat = rng.integers(sizes.sum(), size=n)
    bank_of = np.searchsorted(np.cumsum(sizes), flat, side="right")
    picks = []
    for f, b in zip(flat, bank_of, strict=True):
        k = f - (sizes[:b].sum() if b else 0)
        picks.append((int(b), int(pool[b][1][k]), int(pool[b][2][k])))
    return picks


def sample_pairs(
    banks: list[Bank],
    rng: np.random.Generator,
    batch_size: int,
    retrieval: int,
    visible_share: float = 0.0,
) -> Batch:
    """`batch_size` pairs, categories in equal shares over `banks`, plus `retrieval` twin pairs.

    `visible_share` > 0 draws that share of the pairs (rounded) from the pairs whose goal is in
    view, whatever their category, and the rest as before; 0 (the default) draws exactly the
    batches of the plain category sampling.
    """
    n_visible = int(round(float(visible_share) * batch_size))
    picks: list[tuple[int, int, int]] = []  # (bank, view, goal column)
    per_cat = np.bincount(rng.integers(len(CATEGORIES), size=batch_size - n_visible), minlength=3)
    for c, n in enumerate(per_cat):
        picks += _draw(banks, rng, [bank.category == c for bank in banks], int(n))
    if n_visible:
        masks = [(bank.category >= 0) & (bank.targets["visible"] > 0.5) for bank in banks]
        picks += _draw(banks, rng, masks, n_visible)
    twins: list[tuple[int, int, int]] = []
    all_places = [(b, p) for b, bank in enumerate(banks) for p in range(len(bank.goals))]
    for i in rng.permutation(len(all_places))[:retrieval]:
        b, p = all_places[i]
        tw = np.flatnonzero((banks[b].place == p) & (banks[b].roles == ROLES.index("twin")))[0]
        twins.append((b, int(tw), p))
    index: dict[tuple[int, int], int] = {}

    def slot(b: int, v: int) -> int:
        return index.setdefault((b, v), len(index))

    obs = [slot(b, v) for b, v, _ in picks]
    goal = [slot(b, int(banks[b].goals[g])) for b, _, g in picks]
    twin = [slot(b, v) for b, v, _ in twins]
    twin_goal = [slot(b, int(banks[b].goals[p])) for b, _, p in twins]
    images = np.empty((len(index), *banks[0].images.shape[1:]), np.uint8)
    for (b, v), i in index.items():
        images[i] = banks[b].images[v]
    targets = {
        name: np.array([banks[b].targets[name][v, g] for b, v, g in picks], np.float32)
        for name in TARGETS
    }
    category = np.array([banks[b].category[v, g] for b, v, g in picks], np.int8)
    as_idx = lambda xs: np.array(xs, np.int64)  # noqa: E731
    return Batch(
        images, as_idx(obs), as_idx(goal), targets, category, as_idx(twin), as_idx(twin_goal)
    )


class PairSampler:
    """Batches of view pairs from `slots` scene banks drawn from the seed range [lo, hi)."""

    def __init__(
        self,
        cfg: PairConfig,
        seed_range: tuple[int, int],
        slots: int = 4,
        refresh_every: int = 200,
        batch_size: int = 64,
        retrieval: int = 16,
        seed: int = 0,
        visible_share: float = 0.0,
    ) -> None:
        lo, hi = int(seed_range[0]), int(seed_range[1])
        if hi <= lo or lo < 0:
            raise IgnavError(f"pretraining scene seed range [{lo}, {hi}) is empty")
        if slots < 1 or refresh_every < 1 or batch_size < 1:
            raise IgnavError("pretrain: slots, refresh_every and batch_size must be >= 1")
        if not 0.0 <= float(visible_share) <= 1.0:
            raise IgnavError(f"pretrain.visible_share={visible_share}; give a share in [0, 1]")
        self.visible_share = float(visible_share)
        self.cfg, self.lo, self.hi = cfg, lo, hi
        self.slots, self.refresh_every = int(slots), int(refresh_every)
        self.batch_size, self.retrieval, self.seed = int(batch_size), int(retrieval), int(seed)
        self._banks: dict[int, tuple[int, Bank]] = {}  # slot -> (generation, bank)
        self.scene_seeds: list[int] = []  # every scene a bank was built from in this process
        self.render_s = 0.0  # seconds spent building banks (rendering + labelling)

    def _generation(self, slot: int, step: int) -> int:
        # Slots are staggered, so one bank is rebuilt every refresh_every / slots steps.
        return (step + slot * self.refresh_every // self.slots) // self.refresh_every

    def scene_of(self, slot: int, generation: int) -> int:
        """The scene seed a slot holds in a generation (a pure function of the sampler seed)."""
        rng = np.random.default_rng([self.seed, 7919, slot, generation])
        return int(rng.integers(self.lo, self.hi))

    def scenes_until(self, steps: int) -> list[int]:
        """Every scene seed the banks hold over steps [0, steps) (sorted, unique)."""
        seeds = set()
        for slot in range(self.slots):
            first, last = self._generation(slot, 0), self._generation(slot, max(steps - 1, 0))
            seeds.update(self.scene_of(slot, g) for g in range(first, last + 1))
        return sorted(seeds)

    def banks(self, step: int) -> list[Bank]:
        """The banks in use at `step`, building the ones that changed."""
        import time

        out = []
        for slot in range(self.slots):
            gen = self._generation(slot, step)
            held = self._banks.get(slot)
            if held is None or held[0] != gen:
                seed = self.scene_of(slot, gen)
                t = time.perf_counter()
                bank = build_bank(seed, self.cfg, rng_seed=self.seed * 1_000_003 + gen)
                self.render_s += time.perf_counter() - t
                self._banks[slot] = (gen, bank)
                self.scene_seeds.append(seed)
            out.append(self._banks[slot][1])
        return out

    def batch(self, step: int) -> Batch:
        """The batch of `step` (the same for a given seed and step, whatever ran before)."""
        banks = self.banks(step)
        rng = np.random.default_rng([self.seed, 104729, step])
        return sample_pairs(banks, rng, self.batch_size, self.retrieval, self.visible_share)
