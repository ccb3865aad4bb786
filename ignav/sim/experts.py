"""The experts a trajectory can be recorded from, behind one interface, and a factory for them.

"oracle": the shortest-path follower (reads the scene map and the goal position). "explorer": the
exploring expert (knows only what its depth camera has shown it, and the goal once in view). Both
have `next_action(state, collided)` (collided: the env's flag for the previous action) and
`reset()` (re-plan from the current state after an off-policy action).

`expert_spec` checks and completes a data.expert settings dict (kind, stop_radius, and for the
explorer its full `explorer` settings, so a dataset's fingerprint pins every one of them);
`expert_from_spec` builds the expert for one episode of an env from it.

Where the expert stops (`data.expert.stop_region`). `pose`, the default and the behaviour before the
setting existed: walk to within `stop_radius` of the goal, turn to the goal heading, STOP, so STOP
labels sit only at the goal pose. `region`: STOP wherever the agent is within `radius` (geodesic, m)
of the goal and its heading is within `angle_deg` of the goal heading (the direction the goal image
looks), so the labels cover the part of the success region where the goal view is in front of the
agent; outside it the expert acts as with `pose`. `in_stop_region` is that test, a pure function of
the state's distance and heading (a DAgger relabeller calls it on any visited state);
`RegionStop` wraps an expert with it. A `pose` spec carries no `stop_region` key, so the
fingerprints of datasets collected before the setting existed are unchanged.
"""

from __future__ import annotations

import dataclasses
import math

from ignav.errors import IgnavError
from ignav.sim.agent import AgentState
from ignav.sim.explorer import ExplorerConfig, ExplorerExpert
from ignav.sim.render import Renderer
from ignav.sim.scenes import Scene
from ignav.task import STOP

EXPERT_KINDS = ("oracle", "explorer")
STOP_REGION_KINDS = ("pose", "region")
STOP_REGION_DEFAULTS = {"kind": "pose", "radius": 0.75, "angle_deg": 30.0}


class OracleExpert:
    """The shortest-path follower behind the common expert interface (collisions are ignored)."""

    def __init__(self, nav, goal_xy, goal_heading_rad, stop_radius: float = 0.25, field=None):
        from ignav.sim.nav import ShortestPathFollower

        self._follower = ShortestPathFollower(
            nav, goal_xy, goal_heading_rad, stop_radius, field=field
        )

    def next_action(self, state: AgentState, collided: bool = False) -> int:
        """The oracle's action at `state`."""
        return self._follower.next_action(state)

    def reset(self) -> None:
        """Re-plan from the current state (forget an arrival)."""
        self._follower.reset()


@dataclasses.dataclass(frozen=True)
class StopRegion:
    """Where the `region` expert labels STOP: geodesic distance < radius, heading within angle."""

    radius: float = 0.75
    angle_deg: float = 30.0


def heading_difference_deg(a_rad: float, b_rad: float) -> float:
    """Absolute difference of two headings in degrees, in [0, 180]."""
    d = math.degrees(a_rad - b_rad) % 360.0
    return min(d, 360.0 - d)


def in_stop_region(
    distance: float, heading_rad: float, goal_heading_rad: float, region: StopRegion
) -> bool:
    """True when a state at this geodesic distance (m) and heading is a STOP state of `region`.

    Inside: distance < region.radius and |heading - goal heading| <= region.angle_deg (up to a
    tolerance of 1e-3 degrees, so that 30 admits exactly one 30-degree turn, float32 headings too).
    """
    return distance < region.radius and (
        heading_difference_deg(heading_rad, goal_heading_rad) <= region.angle_deg + 1e-3
    )


def stop_region_of(settings: dict | None) -> StopRegion | None:
    """The StopRegion of a `stop_region` settings dict (None for `pose`); IgnavError if bad."""
    cfg = {**STOP_REGION_DEFAULTS, **dict(settings or {})}
    unknown = sorted(set(cfg) - set(STOP_REGION_DEFAULTS))
    if unknown:
        raise IgnavError(
            f"unknown data.expert.stop_region setting(s) {unknown}; known: {list(STOP_REGION_DEFAULTS)}"
        )
    if cfg["kind"] not in STOP_REGION_KINDS:
        raise IgnavError(
            f"data.expert.stop_region.kind={cfg['kind']!r}: choose one of {list(STOP_REGION_KINDS)}"
        )
    if cfg["kind"] == "pose":
        return None
    radius, angle = cfg["radius"], cfg["angle_deg"]
    if not (isinstance(radius, int | float) and radius > 0):
        raise IgnavError(
            f"data.expert.stop_region.radius={radius!r} must be a distance in metres > 0 "
            "(e.g. 0.75; below sim.success_distance, else STOP labels fall outside success)"
        )
    if not (isinstance(angle, int | float) and 0 <= angle <= 180):
        raise IgnavError(
            f"data.expert.stop_region.angle_deg={angle!r} must be in [0, 180] degrees (e.g. 30)"
        )
    return StopRegion(float(radius), float(angle))


class RegionStop:
    """An expert that STOPs inside a StopRegion and otherwise acts as the expert it wraps."""

    def __init__(self, expert, field, goal_heading_rad: float, region: StopRegion):
        self.expert, self.field, self.region = expert, field, region
        self.goal_heading = float(goal_heading_rad)

    def next_action(self, state: AgentState, collided: bool = False) -> int:
        """STOP inside the region, else the wrapped expert's action."""
        d = self.field.distance(state.x, state.y)
        if in_stop_region(d, state.heading, self.goal_heading, self.region):
            return STOP
        return self.expert.next_action(state, collided)

    def reset(self) -> None:
        """Re-plan from the current state (the wrapped expert's reset)."""
        self.expert.reset()


def check_expert_kind(kind) -> str:
    """The expert name, or IgnavError listing the known ones."""
    if not isinstance(kind, str) or kind not in EXPERT_KINDS:
        raise IgnavError(f"unknown expert {kind!r}: choose one of {list(EXPERT_KINDS)}")
    return kind


def explorer_config(settings: dict | ExplorerConfig | None) -> ExplorerConfig:
    """ExplorerConfig from a plain dict of overrides (IgnavError naming an unknown key)."""
    if isinstance(settings, ExplorerConfig):
        return settings
    settings = dict(settings or {})
    known = {f.name for f in dataclasses.fields(ExplorerConfig)}
    unknown = sorted(set(settings) - known)
    if unknown:
        raise IgnavError(f"unknown explorer setting(s) {unknown}; known: {sorted(known)}")
    return ExplorerConfig(**settings)


def make_expert(
    kind: str,
    scene: Scene,
    nav,
    goal_xy: tuple[float, float],
    goal_heading_rad: float,
    stop_radius: float = 0.25,
    explorer: dict | ExplorerConfig | None = None,
    field=None,
    renderer: Renderer | None = None,
):
    """The expert `kind` ("oracle" or "explorer") for one episode's goal."""
    kind = check_expert_kind(kind)
    if kind == "oracle":
        return OracleExpert(nav, goal_xy, goal_heading_rad, stop_radius, field)
    cfg = dataclasses.replace(explorer_config(explorer), stop_radius=float(stop_radius))
    return ExplorerExpert(scene, goal_xy, goal_heading_rad, cfg, renderer)


def expert_spec(settings: dict) -> dict:
    """data.expert checked and completed: the explorer's settings in full, none for the oracle."""
    spec = dict(settings)
    kind = check_expert_kind(spec.get("kind", "oracle"))
    spec["kind"] = kind
    explorer = spec.pop("explorer", None)
    if kind == "explorer":
        cfg = dataclasses.asdict(explorer_config(explorer))
        cfg.pop("stop_radius")  # the expert's stop_radius applies
        if cfg["trigger"] == "in_view":  # the default adds no key: older stores' fingerprints hold
            cfg.pop("trigger")
        spec["explorer"] = cfg
    region = stop_region_of(spec.pop("stop_region", None))
    if region is not None:  # `pose` (today's behaviour) adds no key: old fingerprints hold
        spec["stop_region"] = {"kind": "region", **dataclasses.asdict(region)}
    return spec


def expert_from_spec(spec: dict | None, env, episode, stop_radius: float = 0.25):
    """The expert of `spec` (data.expert; None: the oracle) for an env's current episode."""
    spec = expert_spec(spec or {})
    expert = make_expert(
        spec["kind"],
        env.scene,
        env.nav,
        episode.goal_position,
        episode.goal_heading,
        stop_radius,
        spec.get("explorer"),
        field=env.field,
    )
    region = stop_region_of(spec.get("stop_region"))
    if region is None:
        return expert
    return RegionStop(expert, env.field, episode.goal_heading, region)
