"""The env protocol: all that rollouts (`ignav.eval.rollout`) and expert collection
(`ignav.data.expert`) read of a simulator, so that another backend (a habitat-sim adapter, say) can
stand in for GridHouse. docs/ENV_PROTOCOL.md describes it; `conformance_problems` checks it, and
tests/sim/test_env_protocol.py runs that check on GridHouse.

The `sim` config group chooses the backend by `_target_` (a class path); without one it is
GridHouse (`ignav.sim.env.GridHouseEnv`), so configs, stores and fingerprints made before the
setting existed are unchanged. `make_env(sim)` builds it with the `sim` settings its constructor
accepts.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ignav.errors import IgnavError
from ignav.task import ACTION_NAMES, CAMERA_INPUTS, NUM_ACTIONS, STEP_INPUT_DIMS, STOP

GRIDHOUSE = "ignav.sim.env.GridHouseEnv"
OBSERVATION_KEYS = ("rgb", "goal_rgb")  # uint8 [H, W, 3]: the agent's view, the goal image
# Every `info` of reset() and step(): (key, what it is).
INFO_KEYS = {
    "episode_id": "the episode's id",
    "num_steps": "steps taken so far",
    "distance_to_goal": "geodesic distance to the goal (m)",
    "success": "STOP called within `success_distance` (false until STOP)",
    "spl": "success weighted by path length (0 until a successful STOP)",
    "soft_spl": "SoftSPL: progress towards the goal weighted by path length",
    "path_length": "metres walked",
    "collided": "the last action was blocked",
    "collision_kind": '"wall", "furniture" or None (another backend may say only "wall")',
    "position": "the agent's (x, y) in the episode's frame (m)",
    "heading": "the agent's heading (rad, the episode's convention)",
}
# Privileged sensors, asked for by name (`env.sensor(name, **kwargs)`): what the privileged stop
# rules, the per-step policy inputs and the goal locator read.
SENSORS = {
    "stop_would_succeed": "bool: a STOP now would succeed (eval.stop=oracle)",
    "at_goal": "bool: inside the STOP region (region=StopRegion(); eval.stop=oracle_view)",
    "goal_overlap": "float: how much of the goal view the current view shows (oracle_seen)",
    "goal_visible": "bool: the goal position is in the field of view, unoccluded",
    "goal_bearing": "float: the goal's bearing from the agent (rad, positive: to the left)",
    "step_inputs": "float32 [E]: model.inputs for this state (names=[...], seen=None|bool)",
}


class Expert(Protocol):
    """An expert bound to an env's current episode (`env.expert(...)`)."""

    def next_action(self, collided: bool = False) -> int:
        """The expert's action in the env's current state (`collided`: the last step's flag)."""

    def reset(self) -> None:
        """Re-plan from the current state (after an action the expert did not choose)."""


class NavEnv(Protocol):
    """What a backend provides (besides gymnasium's observation_space and action_space)."""

    success_distance: float  # metres: a STOP closer than this (geodesic) succeeds
    hfov_deg: float  # the camera's horizontal field of view

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start `options["episode"]` (an `ignav.sim.episodes.Episode`); (obs, info)."""

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        """(obs, reward, terminated: STOP was called, truncated: the step limit, info)."""

    def sensor(self, name: str, **kwargs) -> Any:
        """The privileged sensor `name` (one of SENSORS) in the current state."""

    def expert(self, spec: dict | None = None, stop_radius: float = 0.25) -> Expert:
        """The expert of `spec` (data.expert; None: the shortest-path oracle) for this episode."""


def env_class(sim: Mapping) -> type:
    """The class `sim._target_` names (GridHouse without one); IgnavError naming a bad path."""
    target = str(sim.get("_target_") or GRIDHOUSE)
    module, _, name = target.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError):
        raise IgnavError(
            f"sim._target_={target}: no such class; give an env class's import path "
            f"(the default: {GRIDHOUSE})"
        ) from None
    if not isinstance(cls, type):
        raise IgnavError(f"sim._target_={target} is not a class")
    return cls


def make_env(sim: Mapping | None, **overrides) -> NavEnv:
    """The env of the `sim` settings (a plain mapping): its `_target_` class, given the settings its
    constructor takes (all of them when it takes **kwargs) and `overrides`. GridHouse also gets
    its `scene_cfg` from `sim.scene`, so stores collected with scene overrides replay in the
    same scenes."""
    sim = dict(sim or {})
    cls = env_class(sim)
    if "step_limits" in sim and sim["step_limits"] is not None:
        sim["step_limits"] = {k: int(v) for k, v in dict(sim["step_limits"]).items()}
    params = inspect.signature(cls).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    kwargs = {k: v for k, v in sim.items() if k != "_target_" and (takes_any or k in params)}
    if "scene_cfg" in params:
        from ignav.sim.scenes import scene_config

        kwargs.pop("scene", None)
        kwargs["scene_cfg"] = scene_config(sim)
    kwargs.update(overrides)
    return cls(**kwargs)


# ------------------------------------------------------------------------------------------------
# Conformance
# ------------------------------------------------------------------------------------------------


def _image_problem(what: str, image, shape: tuple | None) -> str | None:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        return f"{what} is not a uint8 array"
    if image.ndim != 3 or image.shape[2] != 3:
        return f"{what} has shape {image.shape}, not [H, W, 3]"
    if shape is not None and image.shape != shape:
        return f"{what} has shape {image.shape}, the observation space says {shape}"
    return None


def _info_problems(info, where: str) -> list[str]:
    if not isinstance(info, Mapping):
        return [f"{where}: info is a {type(info).__name__}, not a dict"]
    out = [f"{where}: info lacks {k!r} ({INFO_KEYS[k]})" for k in INFO_KEYS if k not in info]
    if out:
        return out
    numbers = ("distance_to_goal", "spl", "soft_spl", "path_length", "heading")
    for key in numbers:
        if not isinstance(info[key], int | float | np.floating) or isinstance(info[key], bool):
            out.append(f"{where}: info[{key!r}] is {info[key]!r}, not a number")
    position = info["position"]
    if not (isinstance(position, Sequence | np.ndarray) and len(position) == 2):
        out.append(f"{where}: info['position'] is {position!r}, not (x, y)")
    if not isinstance(info["num_steps"], int | np.integer):
        out.append(f"{where}: info['num_steps'] is {info['num_steps']!r}, not an int")
    return out


# The inputs an env's `step_inputs` sensor gives: all but those a camera computes (the agent's).
SIM_INPUTS = tuple(n for n in STEP_INPUT_DIMS if n not in CAMERA_INPUTS)


def _sensor_problems(env, where: str, inputs: Sequence[str]) -> list[str]:
    out = []
    kinds = {
        "stop_would_succeed": (bool, np.bool_),
        "at_goal": (bool, np.bool_),
        "goal_visible": (bool, np.bool_),
        "goal_overlap": (int, float, np.floating),
        "goal_bearing": (int, float, np.floating),
    }
    for name, kind in kinds.items():
        try:
            value = env.sensor(name)
        except Exception as err:  # the report names what broke
            out.append(f"{where}: sensor({name!r}) raised {type(err).__name__}: {err}")
            continue
        if not isinstance(value, kind):
            out.append(f"{where}: sensor({name!r}) is {value!r} ({SENSORS[name]})")
    try:
        row = env.sensor("step_inputs", names=list(inputs))
        width = sum(STEP_INPUT_DIMS[n] for n in inputs)
        if not (isinstance(row, np.ndarray) and row.dtype == np.float32 and row.shape == (width,)):
            out.append(
                f"{where}: sensor('step_inputs', names={list(inputs)}) is not float32 [{width}]"
            )
    except Exception as err:
        out.append(f"{where}: sensor('step_inputs') raised {type(err).__name__}: {err}")
    return out


def conformance_problems(
    make: Callable[[], Any], episodes: Sequence, inputs: Sequence[str] = SIM_INPUTS
) -> list[str]:
    """What breaks the protocol when an env from `make()` runs its own expert through `episodes`
    (empty: it conforms). Checked: the attributes, the observation and info keys and types after
    reset and every step, every sensor at every step, the expert's actions, and that a STOP (the
    expert's, and one at the start) ends the episode with `info["success"]` equal to what
    `stop_would_succeed` said just before it."""
    env = make()
    out = []
    for attr in ("success_distance", "hfov_deg"):
        value = getattr(env, attr, None)
        if not (isinstance(value, int | float) and 0 < value < math.inf):
            out.append(f"env.{attr} is {value!r}, not a positive number")
    space = getattr(getattr(env, "observation_space", None), "spaces", {})
    for ep in episodes:
        where = f"episode {ep.episode_id}"
        obs, info = env.reset(options={"episode": ep})
        try:
            expert = env.expert()
        except Exception as err:
            return [*out, f"{where}: env.expert() raised {type(err).__name__}: {err}"]
        collided, step = False, 0
        while True:
            at = f"{where} step {step}"
            for key in OBSERVATION_KEYS:
                if key not in obs:
                    out.append(f"{at}: the observation lacks {key!r}")
                    continue
                shape = getattr(space.get(key), "shape", None)
                problem = _image_problem(f"{at}: obs[{key!r}]", obs[key], shape)
                out += [problem] if problem else []
            out += _info_problems(info, at)
            out += _sensor_problems(env, at, inputs)
            if out:
                return out
            action = expert.next_action(collided)
            if not (isinstance(action, int | np.integer) and 0 <= action < NUM_ACTIONS):
                return [f"{at}: the expert's action {action!r} is not one of {ACTION_NAMES}"]
            would = bool(env.sensor("stop_would_succeed"))
            result = env.step(int(action))
            if not (isinstance(result, tuple) and len(result) == 5):
                return [f"{at}: step() returned {type(result).__name__}, not a 5-tuple"]
            obs, _reward, terminated, truncated, info = result
            collided = bool(info.get("collided", False))
            step += 1
            if action == STOP and not terminated:
                return [f"{at}: STOP did not terminate the episode"]
            if terminated:
                if action != STOP:
                    out.append(f"{at}: the episode terminated without STOP")
                if bool(info.get("success")) != would:
                    out.append(
                        f"{at}: info['success']={info.get('success')} after STOP, but "
                        f"sensor('stop_would_succeed') said {would} just before"
                    )
                out += _info_problems(info, f"{at} (final)")
                break
            if truncated:
                break
        # A STOP right at the start: where an episode begins, STOP must say what the sensor said.
        env.reset(options={"episode": ep})
        would = bool(env.sensor("stop_would_succeed"))
        _obs, _reward, terminated, _truncated, info = env.step(STOP)
        if not terminated or bool(info.get("success")) != would:
            out.append(
                f"{where}: a STOP at the start gave terminated={terminated}, "
                f"info['success']={info.get('success')}, but sensor('stop_would_succeed') said "
                f"{would} just before"
            )
    return out
