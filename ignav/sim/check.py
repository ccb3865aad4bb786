"""Episodes checked against the scenes they name, before anything is rolled out in them.

An episode file holds scene ids, not scenes: a scene is regenerated from its id and the scene config
(`sim.scene`). An episode from another dataset, a hand-edited file or a store collected with other
`sim.scene` settings would otherwise run in a scene whose geometry is not the one its start, goal
and geodesic distance were sampled in, and its SPL and difficulty label would mean nothing. Each
episode must stand at a free start and goal in one connected component of the regenerated scene, at
the geodesic distance recorded in the file (within `GEODESIC_TOLERANCE`).

Scenes and distance fields come from the env's caches (`ignav.sim.env.load_scene`), so the rollouts
that follow reuse them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from ignav.errors import IgnavError
from ignav.sim.episodes import Episode
from ignav.sim.scenes import SceneConfig, scene_config

GEODESIC_TOLERANCE = 0.01  # metres; the same code gives the same distance, so this is only slack
_FIX = (
    "the episode file does not belong to these scenes: rebuild it with `python -m ignav.collect`, "
    "or give the `sim.scene` settings it was collected with"
)


def _scene_cfg(sim) -> SceneConfig | None:
    """The SceneConfig of a sim config (a mapping or an OmegaConf node), or of a SceneConfig."""
    if sim is None or isinstance(sim, SceneConfig):
        return sim
    if hasattr(sim, "_metadata"):  # an OmegaConf node: plain containers for the frozen dataclass
        from omegaconf import OmegaConf

        sim = OmegaConf.to_container(sim, resolve=True)
    if not isinstance(sim, Mapping):
        raise IgnavError(f"sim settings must be a mapping, got {type(sim).__name__}")
    return scene_config(dict(sim))


def episode_problem(episode: Episode, scene_cfg: SceneConfig | None = None) -> str | None:
    """Why `episode` does not fit the scene it names (None when it does)."""
    from ignav.sim.env import load_scene  # the env's scene cache, shared with the rollouts

    _, nav = load_scene(episode.scene_id, scene_cfg)
    for what, xy in (("start", episode.start_position), ("goal", episode.goal_position)):
        if not nav.is_free(*xy):
            return f"its {what} {tuple(round(v, 3) for v in xy)} is not free space in the scene"
    if nav.component_at(*episode.start_position) != nav.component_at(*episode.goal_position):
        return "its start and goal are not connected in the scene"
    actual = nav.distance_field(episode.goal_position).distance(*episode.start_position)
    if not math.isfinite(actual):
        return "its goal cannot be reached from its start in the scene"
    if abs(actual - episode.geodesic_distance) > GEODESIC_TOLERANCE:
        return (
            f"its recorded geodesic distance is {episode.geodesic_distance:.2f} m but the scene's "
            f"is {actual:.2f} m"
        )
    return None


def check_episodes(episodes: Iterable[Episode], sim=None) -> list[Episode]:
    """Return `episodes` if each fits the scene it names; else IgnavError naming the first that does not.

    `sim`: the sim settings the episodes will run with (their `scene` entry picks the scene config),
    a SceneConfig, or None for the simulator's default scenes.
    """
    episodes = list(episodes)
    scene_cfg = _scene_cfg(sim)
    for episode in episodes:
        problem = episode_problem(episode, scene_cfg)
        if problem:
            raise IgnavError(
                f"episode {episode.episode_id!r} does not fit its scene {episode.scene_id}: "
                f"{problem}; {_FIX}"
            )
    return episodes


__all__ = ["GEODESIC_TOLERANCE", "check_episodes", "episode_problem"]
