"""The agent beside the model: raw observations in, actions out (`Agent.from_config(cfg.eval,
module)`, then `reset(batch)` / `select_action(batch)`), and the parts it composes: the camera stop
(`detector`) and its look-around (`scan`). Privileged signals reach it as observation keys that the
env's named sensors fill (`Agent.sensors`), never by reading an env."""

from ignav.agent.agent import Agent, check_stop_settings, eval_settings, settings_of

__all__ = ["Agent", "check_stop_settings", "eval_settings", "settings_of"]
