"""Backends for the env-protocol tests: one that offers nothing but the protocol, and broken ones."""

from __future__ import annotations

from ignav.sim.env import GridHouseEnv
from ignav.sim.protocol import make_env


class ProtocolOnlyEnv:
    """GridHouse seen only through the env protocol (ignav.sim.protocol): no state, path, scene or
    navigation grid to read, so a rollout or a collection that runs on it reads nothing else."""

    def __init__(self, **settings) -> None:  # every `sim` setting, as a backend may take them
        self._env = make_env(settings)  # GridHouse, from the settings it takes
        self.observation_space = self._env.observation_space
        self.action_space = self._env.action_space
        self.success_distance = self._env.success_distance
        self.hfov_deg = self._env.hfov_deg

    def reset(self, *, seed=None, options=None):
        return self._env.reset(seed=seed, options=options)

    def step(self, action):
        return self._env.step(action)

    def sensor(self, name, **kwargs):
        return self._env.sensor(name, **kwargs)

    def expert(self, spec=None, stop_radius=0.25):
        return self._env.expert(spec, stop_radius)

    def close(self) -> None:
        self._env.close()


class NoPoseEnv(GridHouseEnv):
    """Breaks the protocol: its info has no pose."""

    def _info(self) -> dict:
        info = super()._info()
        del info["position"], info["heading"]
        return info


class OptimistEnv(GridHouseEnv):
    """Breaks the protocol: its oracle sensor always says a STOP would succeed."""

    def sensor(self, name, **kwargs):
        return True if name == "stop_would_succeed" else super().sensor(name, **kwargs)
