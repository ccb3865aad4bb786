"""The rows of an evaluation: which agents (`agent`/`ckpt_path`, or `ckpts` plus `baselines`), built.

`agent=learned ckpt_path=<run dir or .ckpt>`, `agent=expert`, `agent=random`,
`agent=random_no_stop` (uniform over the three moves, never STOP: it fails by timeout, and its
SPL, SoftSPL and distance show how far chance gets); or several rows at once with
`ckpts={ours: <run a>, BC-GRU: <run b>}` plus `baselines=[expert, random, random_no_stop]`, which
gives the comparison rows of the paper's Table 2 from one command.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ignav.agent import Agent
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_checkpoint, pick_device, warn_sim_mismatch
from ignav.eval.rollout import ExpertAgent, RandomAgent

BASELINES = ("expert", "random", "random_no_stop")


def agent_specs(cfg) -> list[tuple[str, str, str | None]]:
    """(label, kind, checkpoint) for every row to evaluate, from agent/ckpt_path or ckpts+baselines."""
    specs: list[tuple[str, str, str | None]] = []
    ckpts = cfg.get("ckpts") or {}
    if isinstance(ckpts, Mapping) and ckpts:
        specs += [(str(label), "learned", str(path)) for label, path in ckpts.items()]
    elif ckpts:
        raise IgnavError("ckpts must be a mapping label: checkpoint, e.g. ckpts='{ours: runs/a}'")
    else:
        kind = cfg.agent
        if kind not in ("learned", *BASELINES):
            raise IgnavError(f"agent must be one of learned, {', '.join(BASELINES)}, got {kind!r}")
        label = cfg.get("label") or ("ours" if kind == "learned" else kind)
        specs.append((label, kind, cfg.get("ckpt_path") if kind == "learned" else None))
    for b in cfg.get("baselines") or []:
        if b not in BASELINES:
            raise IgnavError(f"baselines may name {', '.join(BASELINES)}, got {b!r}")
        if b not in [s[0] for s in specs]:
            specs.append((str(b), str(b), None))
    return specs


def build_agent(kind: str, ckpt: str | None, cfg, label: str) -> tuple[object, Path | None]:
    """(the agent of one row, the checkpoint file it was built from or None for a baseline)."""
    if kind == "expert":
        return ExpertAgent(), None
    if kind == "random":
        return RandomAgent(), None
    if kind == "random_no_stop":
        return RandomAgent(stop=False), None
    path, module = load_checkpoint(ckpt, pick_device(cfg.get("device", "auto")))
    warn_sim_mismatch(path, cfg.sim, label)
    return Agent.from_config(cfg.eval, module, name=label), path
