"""GridHouse: the embedded simulator (scenes, ray-cast rendering, navigation, episodes, gymnasium env).

Importing the package registers the gymnasium id "ignav/GridHouse-v0". numpy/numba/gymnasium only.
"""

from ignav.sim.agent import AgentState, step_agent
from ignav.sim.env import GridHouseEnv
from ignav.sim.episodes import Episode, load_episodes, sample_episodes, save_episodes
from ignav.sim.nav import DistanceField, NavGrid, ShortestPathFollower
from ignav.sim.render import Renderer
from ignav.sim.scenes import Scene, SceneConfig, make_scene, scene_from_id
from ignav.task import (  # the task's shared names, re-exported as part of the simulator's API
    ACTION_NAMES,
    DIFFICULTIES,
    MOVE_FORWARD,
    NUM_ACTIONS,
    PATH_TYPES,
    STOP,
    TURN_LEFT,
    TURN_RIGHT,
)

__all__ = [
    "ACTION_NAMES",
    "DIFFICULTIES",
    "MOVE_FORWARD",
    "NUM_ACTIONS",
    "PATH_TYPES",
    "STOP",
    "TURN_LEFT",
    "TURN_RIGHT",
    "AgentState",
    "DistanceField",
    "Episode",
    "GridHouseEnv",
    "NavGrid",
    "Renderer",
    "Scene",
    "SceneConfig",
    "ShortestPathFollower",
    "load_episodes",
    "make_scene",
    "sample_episodes",
    "save_episodes",
    "scene_from_id",
    "step_agent",
]
