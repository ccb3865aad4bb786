"""Online evaluation end to end: episodes, agents from checkpoints or baselines, rollouts, outputs.

`evaluate(cfg)` is what `python -m ignav.evaluate` runs; the Hydra app itself stays thin. Agents:
`agent=learned ckpt_path=<run dir or .ckpt>`, `agent=expert`, `agent=random`; or several rows at
once with `ckpts={ours: <run a>, BC-GRU: <run b>}` plus `baselines=[expert, random]`, which prints
the comparison rows of the paper's Table 2 from one command. A learned agent is rebuilt from the
checkpoint's own hyper-parameters (the run's saved config), never from the evaluate config.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ignav.errors import IgnavError
from ignav.eval.rollout import (
    ExpertAgent,
    LearnedAgent,
    RandomAgent,
    make_env_factory,
    rollout,
)
from ignav.eval.tables import full_markdown, summarize, table2_markdown, write_results
from ignav.report.wandb_panels import log_run_panels, wandb_identity

BASELINES = ("expert", "random")
log = logging.getLogger(__name__)


# ------------------------------------------------------------------------------------------------
# Episodes
# ------------------------------------------------------------------------------------------------


def resolve_episodes_path(episodes: str | None, data_dir: str) -> Path:
    """The Habitat json.gz to evaluate: given, beside a given store, or `<data.dir>/test.json.gz`."""
    if not episodes:
        return Path(data_dir) / "test.json.gz"
    p = Path(episodes)
    if p.suffix == ".zarr" or p.is_dir():
        # A store's episodes live beside it: test.zarr -> test.json.gz
        return p.with_name(p.name.removesuffix(".zarr") + ".json.gz")
    return p


def load_eval_episodes(path, num_per_category: int | None = None, seed: int = 0) -> list:
    """Load GridHouse episodes (IgnavError for a missing file or another simulator's episodes)."""
    from ignav.sim.episodes import load_episodes

    path = Path(path)
    if not path.exists():
        raise IgnavError(
            f"episode file {path} does not exist; build the test split with "
            f"`python -m ignav.collect` or pass episodes=<file.json.gz>"
        )
    try:
        episodes = load_episodes(path)
    except IgnavError:
        raise
    except Exception as err:  # a json.gz of another format: say which file and why
        raise IgnavError(
            f"{path} is not a GridHouse episode file ({type(err).__name__}: {err})"
        ) from None
    foreign = [e.scene_id for e in episodes if not str(e.scene_id).startswith("gridhouse/")]
    if foreign:
        raise IgnavError(
            f"{path} holds episodes of another simulator (scene_id {foreign[0]!r}); "
            "ignav evaluates GridHouse episodes (scene_id 'gridhouse/<seed>')"
        )
    if not episodes:
        raise IgnavError(f"{path} holds no episodes")
    return sample_per_category(episodes, num_per_category, seed)


def sample_per_category(episodes: list, n: int | None, seed: int = 0) -> list:
    """A seeded random sample of up to n episodes per (path type, difficulty), in input order."""
    if not n:
        return list(episodes)
    if n < 0:
        raise IgnavError(f"num_per_category must be >= 1 (or null for all), got {n}")
    rng = np.random.default_rng(seed)
    groups: dict[tuple[str, str], list[int]] = {}
    # Sorting by id first makes the sample independent of the file's episode order.
    order = sorted(range(len(episodes)), key=lambda i: episodes[i].episode_id)
    for i in order:
        groups.setdefault((episodes[i].path_type, episodes[i].difficulty), []).append(i)
    keep: set[int] = set()
    for key in sorted(groups):
        idx = groups[key]
        keep.update(idx if len(idx) <= n else rng.choice(idx, size=n, replace=False).tolist())
    return [e for i, e in enumerate(episodes) if i in keep]


# ------------------------------------------------------------------------------------------------
# Agents
# ------------------------------------------------------------------------------------------------


def resolve_checkpoint(ckpt_path) -> Path:
    """A .ckpt path from a checkpoint file, or from a run directory: the checkpoint its test used."""
    if not ckpt_path:
        raise IgnavError(
            "agent=learned needs ckpt_path=<run dir or .ckpt file> (or agent=expert / agent=random)"
        )
    p = Path(str(ckpt_path))
    if p.is_dir():
        p = _best_or_last(p / "checkpoints")
    if not p.is_file():
        raise IgnavError(
            f"checkpoint {p} does not exist; pass ckpt_path=<run dir> or "
            "<run dir>/checkpoints/<epoch_NNN|last>.ckpt of a `python -m ignav.train` run"
        )
    return p


def _best_or_last(ckpt_dir: Path) -> Path:
    """The monitored (best) checkpoint recorded in last.ckpt, so online and offline use one model."""
    last = ckpt_dir / "last.ckpt"
    try:
        callbacks = torch.load(last, map_location="cpu", weights_only=False).get("callbacks", {})
    except Exception:
        return last  # missing or unreadable: resolve_checkpoint / load report it
    for state in callbacks.values():
        best = state.get("best_model_path") if state.get("monitor") else None
        # By file name inside this run's folder: the recorded path is absolute and a run may move.
        if best and (ckpt_dir / Path(best).name).is_file():
            return ckpt_dir / Path(best).name
    return last


def load_learned_module(ckpt_path, device: str = "cpu"):
    """Rebuild a GCBCModule from a checkpoint's own hyper-parameters, in eval mode on `device`."""
    path = resolve_checkpoint(ckpt_path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise IgnavError(f"{path} is not a PyTorch checkpoint ({type(err).__name__})") from None
    state = ckpt.get("state_dict") if isinstance(ckpt, dict) else None
    hparams = ckpt.get("hyper_parameters") if isinstance(ckpt, dict) else None
    # GCBCModule saves its encoder/policy configs and T as hyper-parameters; nothing else does.
    if (
        not isinstance(state, dict)
        or not isinstance(hparams, Mapping)
        or not {"encoder", "policy", "context_length"} <= set(hparams)
        or not any(k.startswith("policy.") for k in state)
    ):
        raise IgnavError(
            f"{path} is not an ignav checkpoint (no GCBC policy weights and hyper-parameters); "
            "use a checkpoint written by `python -m ignav.train`"
        )
    from ignav.models.module import GCBCModule

    try:
        module = GCBCModule.load_from_checkpoint(path, map_location="cpu", weights_only=False)
    except IgnavError:
        raise
    except Exception as err:
        raise IgnavError(f"{path} could not be rebuilt as an ignav model: {err}") from None
    return module.to(device).eval()


def pick_device(device: str) -> str:
    """`auto` -> cuda when available, else cpu."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return device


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
            raise IgnavError(f"agent must be learned, expert or random, got {kind!r}")
        label = cfg.get("label") or ("ours" if kind == "learned" else kind)
        specs.append((label, kind, cfg.get("ckpt_path") if kind == "learned" else None))
    for b in cfg.get("baselines") or []:
        if b not in BASELINES:
            raise IgnavError(f"baselines may name expert and random, got {b!r}")
        if b not in [s[0] for s in specs]:
            specs.append((str(b), str(b), None))
    return specs


def build_agent(kind: str, ckpt: str | None, cfg, label: str):
    """Instantiate one agent of the given kind."""
    if kind == "expert":
        return ExpertAgent()
    if kind == "random":
        return RandomAgent()
    module = load_learned_module(ckpt, pick_device(cfg.get("device", "auto")))
    warn_sim_mismatch(resolve_checkpoint(ckpt), cfg.sim, label)
    return LearnedAgent(
        module,
        k=cfg.sampling.k,
        temperature=cfg.sampling.temperature,
        context_length=cfg.get("context_length"),
        name=label,
    )


def warn_sim_mismatch(ckpt: Path, sim_cfg, label: str) -> list[str]:
    """Warn when the camera settings differ from those the run was trained with (its config.yaml)."""
    from omegaconf import OmegaConf

    saved = ckpt.parent.parent / "config.yaml"
    if not saved.is_file():
        return []
    run_sim = OmegaConf.load(saved).get("sim") or {}
    keys = ("width", "height", "hfov_deg", "camera_height")
    diffs = [
        f"sim.{k}={sim_cfg.get(k)} (trained with {run_sim.get(k)})"
        for k in keys
        if k in run_sim and k in sim_cfg and run_sim.get(k) != sim_cfg.get(k)
    ]
    if diffs:
        # A deliberate robustness test is allowed, so this warns instead of failing.
        log.warning("%s: observations differ from training: %s", label, ", ".join(diffs))
    return diffs


# ------------------------------------------------------------------------------------------------
# Evaluate
# ------------------------------------------------------------------------------------------------


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def picture_sample(episodes: list, n: int, seed: int) -> list[str]:
    """Episode ids for videos: round-robin over categories, seeded within each category."""
    if n <= 0:
        return []
    rng = np.random.default_rng(seed)
    groups: dict[tuple[str, str], list[str]] = {}
    for e in sorted(episodes, key=lambda e: e.episode_id):
        groups.setdefault((e.path_type, e.difficulty), []).append(e.episode_id)
    queues = [list(rng.permutation(groups[k])) for k in sorted(groups)]
    picked: list[str] = []
    while len(picked) < n and any(queues):
        for q in queues:
            if q and len(picked) < n:
                picked.append(str(q.pop(0)))
    return picked


def evaluate(cfg, output_dir, overrides: list[str] | None = None) -> dict[str, Any]:
    """Run every configured agent on the episodes, write tables, pictures and per-episode lines."""
    out = Path(output_dir)
    path = resolve_episodes_path(cfg.get("episodes"), cfg.data.dir)
    episodes = load_eval_episodes(path, cfg.get("num_per_category"), cfg.seed)
    specs = agent_specs(cfg)
    agents = [(label, build_agent(kind, ckpt, cfg, label)) for label, kind, ckpt in specs]
    make_env = make_env_factory(cfg.sim)
    video = cfg.get("video") or {}
    picked = picture_sample(episodes, int(video.get("num_episodes", 0)), cfg.seed)
    frame_fn = None
    if picked:
        from ignav.eval.video import topdown_frame_fn

        frame_fn = topdown_frame_fn()

    summaries: dict[str, list[dict]] = {}
    records: list[dict] = []
    per_agent: dict[str, list] = {}
    speed: dict[str, float] = {}
    elapsed: dict[str, float] = {}
    for label, agent in agents:
        timings: dict = {}
        t0 = time.perf_counter()
        results = rollout(
            agent,
            episodes,
            make_env,
            batch_size=int(cfg.batch_size),
            seed=int(cfg.seed),
            success_distance=float(cfg.sim.success_distance),
            record=set(picked),
            frame_fn=frame_fn,
            progress=bool(cfg.get("progress", False)),
            timings=timings,
        )
        elapsed[label] = time.perf_counter() - t0
        speed[label] = timings.get("steps", 0) / max(elapsed[label], 1e-9)
        log.info("%s: %d episodes in %.1f s", label, len(results), elapsed[label])
        per_agent[label] = results
        summaries[label] = summarize(results, int(cfg.bootstrap.num_resamples), int(cfg.seed))
        records += [{"agent": label, **r.to_json()} for r in results]
    extra = {
        "overrides": list(overrides or []),
        "agents_spec": [
            {
                "label": label,
                "kind": kind,
                "checkpoint": str(resolve_checkpoint(ckpt)) if ckpt else None,
            }
            for label, kind, ckpt in specs
        ],
        "episodes_file": str(path),
        "num_episodes": len(episodes),
        "sampling": {"k": int(cfg.sampling.k), "temperature": float(cfg.sampling.temperature)},
        "seed": int(cfg.seed),
        "batch_size": int(cfg.batch_size),
        "agent_steps_per_s": speed,
        "agent_wall_s": elapsed,
    }
    files = write_results(out, summaries, records, extra)
    pictures = write_pictures(out, per_agent, picked, make_env, video) if picked else {}
    return {"summaries": summaries, "files": files, "pictures": pictures, **extra}


def write_pictures(out: Path, per_agent: Mapping[str, list], picked, make_env, video) -> dict:
    """Videos and final-path PNGs (agent path beside the shortest path) of the picked episodes."""
    from ignav.eval.video import save_path_figure, write_video
    from ignav.sim.topdown import draw_topdown

    wanted = set(picked)
    env = make_env()
    written: dict[str, list[str]] = {"videos": [], "paths": []}
    for label, results in per_agent.items():
        for r in results:
            if r.episode_id not in wanted:
                continue
            name = _safe(f"{label}_{r.episode_id}")
            if r.frames:
                p = write_video(
                    out / "videos" / name,
                    r.frames,
                    int(video.get("fps", 8)),
                    video.get("format", "gif"),
                )
                written["videos"].append(str(p))
            if video.get("path_png", True):
                env.reset(options={"episode": r.episode})
                ep = r.episode
                common = {
                    "start": (*ep.start_position, ep.start_heading),
                    "goal": (*ep.goal_position, ep.goal_heading),
                }
                # The geodesic polyline from the start, on the env's distance field to this goal.
                shortest = env.field.shortest_path(tuple(ep.start_position))
                mine = draw_topdown(env.scene, path=r.path, **common)
                best = draw_topdown(env.scene, shortest_path=shortest, **common)
                title = (
                    f"{label} {r.episode_id} ({r.path_type}/{r.difficulty}): success {r.success:.0f}, "
                    f"SPL {r.spl:.2f}, {r.episode_length} steps, geodesic {r.geodesic_distance:.2f} m"
                )
                p = save_path_figure(out / "paths" / f"{name}.png", mine, best, title, label)
                written["paths"].append(str(p))
    return written


def print_and_log(result: dict, logger_cfg, title: str = "Online evaluation") -> None:
    """Print the tables and log metrics, tables and pictures to the configured loggers."""
    summaries = result["summaries"]
    print(full_markdown(summaries, title))
    print(f"results: {result['files']['markdown'].parent}")
    for logger in _instantiate_loggers(logger_cfg):
        metrics = {}
        for label, rows in summaries.items():
            overall = rows[-1]
            for key in ("success", "spl", "soft_spl", "nrns_success", "distance_to_goal"):
                if not math.isnan(overall[key]):
                    metrics[f"online/{label}/{key}"] = overall[key]
        logger.log_metrics(metrics)
        logger.finalize("success")
        if type(logger).__name__ == "WandbLogger":
            _log_wandb(logger, result, table2_markdown(summaries))
            log_run_panels(logger.experiment, result["files"]["summary"].parent)
            import wandb

            wandb.finish()  # one W&B run per (multirun) job


def _instantiate_loggers(logger_cfg) -> list:
    if not logger_cfg:
        return []
    from hydra.utils import instantiate

    cfgs = [logger_cfg] if "_target_" in logger_cfg else list(logger_cfg.values())
    loggers = []
    for c in cfgs:
        if not c or "_target_" not in c:
            continue
        kw = {}
        if str(c["_target_"]).endswith("WandbLogger"):
            kw["job_type"] = "evaluate"
            kw.update(wandb_identity(c.get("group")))  # group: experiment (and sweep)
            if str(c.get("offline", "auto")) == "auto":
                # Offline unless the user asked for online W&B (API key or WANDB_MODE=online).
                online = os.environ.get("WANDB_MODE") == "online" or "WANDB_API_KEY" in os.environ
                kw["offline"] = not online
        loggers.append(instantiate(c, **kw))
    return loggers


def _log_wandb(logger, result: dict, markdown: str) -> None:
    import wandb

    from ignav.eval.tables import csv_columns

    table = wandb.Table(columns=csv_columns())
    for label, rows in result["summaries"].items():
        for r in rows:
            table.add_data(label, *[r[c] for c in csv_columns()[1:]])
    payload: dict[str, Any] = {
        "online/table": table,
        "online/table_md": wandb.Html(f"<pre>{markdown}</pre>"),
    }
    for p in result["pictures"].get("videos", []):
        payload[f"online/video/{Path(p).stem}"] = wandb.Video(p, format=Path(p).suffix[1:])
    for p in result["pictures"].get("paths", []):
        payload[f"online/path/{Path(p).stem}"] = wandb.Image(p)
    logger.experiment.log(payload)


def dump_summary(result: dict) -> str:
    """The overall figures per agent as one JSON line (handy for scripts)."""
    return json.dumps({k: v[-1] for k, v in result["summaries"].items()})
