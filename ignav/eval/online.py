"""Online evaluation: every configured agent rolled out on the same episodes, then the result files.

`evaluate(cfg, output_dir)` is what `python -m ignav.evaluate` runs: the episodes
(ignav.eval.episodes), the agent rows (ignav.eval.agents), one batched rollout per agent
(ignav.eval.rollout), the tables and per-episode lines (ignav.eval.tables) and the pictures of a
seeded sample of episodes (ignav.eval.pictures). Sampling, stop rule, seed, batch size, context
length and bootstrap come from the `eval.*` settings.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from ignav.eval.agents import agent_specs, build_agent
from ignav.eval.episodes import load_eval_episodes, picture_sample, resolve_episodes_path
from ignav.eval.pictures import write_pictures
from ignav.eval.rollout import make_env_factory, rollout
from ignav.eval.tables import summarize, write_results
from ignav.eval.video import topdown_frame_fn
from ignav.io import atomic_file

log = logging.getLogger(__name__)


def camera_notes(cfg, agents) -> list[str]:
    """Lines every table of this evaluation carries: where a learned row's goal inputs came from
    when the camera, not the simulator, gave them (`eval.goal_source=tracker`)."""
    learned = [label for label, agent, _ in agents if getattr(agent, "goal_source", None)]
    if not learned:
        return []
    return [
        f"{', '.join(learned)}: camera only at test. Every goal input came from the goal tracker "
        f"(eval.goal_source=tracker, localiser {cfg.eval.tracking.localizer}), not the "
        "simulator; the policy was trained with the privileged pose."
    ]


def evaluate(cfg, output_dir, overrides: list[str] | None = None) -> dict[str, Any]:
    """Run every configured agent on the episodes, write tables, pictures and per-episode lines."""
    out = Path(output_dir)
    online, sampling = cfg.eval.online, cfg.eval.sampling
    seed = int(online.seed)
    path = resolve_episodes_path(cfg.get("episodes"), cfg.data.dir)
    data = None if cfg.get("episodes") else cfg.data  # the episodes of that dataset's test split
    episodes = load_eval_episodes(path, cfg.get("num_per_category"), seed, cfg.sim, data=data)
    specs = agent_specs(cfg)
    agents = [(label, *build_agent(kind, ckpt, cfg, label)) for label, kind, ckpt in specs]
    make_env = make_env_factory(cfg.sim)
    video = cfg.get("video") or {}
    picked = picture_sample(episodes, int(video.get("num_episodes", 0)), seed)
    frame_fn = topdown_frame_fn() if picked else None

    summaries: dict[str, list[dict]] = {}
    records: list[dict] = []
    per_agent: dict[str, list] = {}
    speed: dict[str, float] = {}
    elapsed: dict[str, float] = {}
    for label, agent, _ in agents:
        timings: dict = {}
        t0 = time.perf_counter()
        results = rollout(
            agent,
            episodes,
            make_env,
            batch_size=int(online.batch_size),
            seed=seed,
            record=set(picked),
            frame_fn=frame_fn,
            progress=bool(cfg.get("progress", False)),
            timings=timings,
        )
        elapsed[label] = time.perf_counter() - t0
        speed[label] = timings.get("steps", 0) / max(elapsed[label], 1e-9)
        log.info("%s: %d episodes in %.1f s", label, len(results), elapsed[label])
        per_agent[label] = results
        summaries[label] = summarize(results, int(online.bootstrap_resamples), seed)
        records += [{"agent": label, **r.to_json()} for r in results]
    extra = {
        "overrides": list(overrides or []),
        "agents_spec": [
            {"label": label, "kind": kind, "checkpoint": str(ckpt) if ckpt else None}
            for (label, kind, _), (_, _, ckpt) in zip(specs, agents)
        ],
        "episodes_file": str(path),
        "num_episodes": len(episodes),
        "sampling": {"k": int(sampling.k), "temperature": float(sampling.temperature)},
        "stop": str(cfg.eval.stop),
        "stop_head": dict(cfg.eval.stop_head),
        "stop_prob": float(cfg.eval.stop_prob),
        "stop_detector": dict(cfg.eval.stop_detector),
        "seed": seed,
        "batch_size": int(online.batch_size),
        "agent_steps_per_s": speed,
        "agent_wall_s": elapsed,
        "goal_source": cfg.eval.get("goal_source"),
        "notes": camera_notes(cfg, agents),
    }
    files = write_results(out, summaries, records, extra)
    # The resolved config beside the results (as a train run keeps its own): the report reads the
    # run's data.dir and settings from it, not from a re-resolution in its own environment.
    with atomic_file(out / "config.yaml") as tmp:
        tmp.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    pictures = write_pictures(out, per_agent, picked, make_env, video) if picked else {}
    return {"summaries": summaries, "files": files, "pictures": pictures, **extra}
