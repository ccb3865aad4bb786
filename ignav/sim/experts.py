"""The experts a trajectory can be recorded from, behind one interface, and a factory for them.

"oracle": the shortest-path follower (reads the scene map and the goal position). "explorer": the
exploring expert (knows only what its depth camera has shown it, and the goal once in view). Both
have `next_action(state, collided)` (collided: the env's flag for the previous action) and
`reset()` (re-plan from the current state after an off-policy action).

`expert_spec` checks and completes a data.expert settings dict (kind, stop_radius, and for the
explorer its full `explorer` settings, so a dataset's fingerprint pins every one of them);
`expert_from_spec` builds the expert for one episode of an env from it.
"""

from __future__ import annotations

import dataclasses

from ignav.errors import IgnavError
from ignav.sim.agent import AgentState
from ignav.sim.explorer import ExplorerConfig, ExplorerExpert
from ignav.sim.render import Renderer
from ignav.sim.scenes import Scene

EXPERT_KINDS = ("oracle", "explorer")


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
        spec["explorer"] = cfg
    return spec


def expert_from_spec(spec: dict | None, env, episode, stop_radius: float = 0.25):
    """The expert of `spec` (data.expert; None: the oracle) for an env's current episode."""
    spec = expert_spec(spec or {})
    return make_expert(
        spec["kind"],
        env.scene,
        env.nav,
        episode.goal_position,
        episode.goal_heading,
        stop_radius,
        spec.get("explorer"),
        field=env.field,
    )
