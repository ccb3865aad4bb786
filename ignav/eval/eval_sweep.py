"""Experiments that sweep only `eval.*` settings, on `ignav.train`: train once, evaluate at each value.

An experiment such as `ablate_topk` declares its sweep as Hydra sweeper params
(`hydra.sweeper.params: {eval.sampling.k: 1,2,3,4}`), so `ignav.evaluate -m +experiment=ablate_topk`
runs one job per value. On `ignav.train` those values change no training, so:

- `eval_sweep_jobs` reads the sweep and `run_eval_sweep` evaluates the trained checkpoint online
  on the dataset's test episodes once per value, after the offline test (`test=false` skips both):
  `ignav.eval.online.evaluate` with `ignav.evaluate`'s defaults, no videos, no logger, each job in
  `<run>/eval_sweep/<n>/` as an evaluate run of its own; then the sweep table and plot there
  (`ignav.eval.tables.write_sweep`: sweep.md, sweep.csv, sweep_stops.png). The report reads that
  folder as a sweep beside the train run;
- in a multirun, `EvalSweepGuard` (a Hydra callback of conf/train.yaml) takes such a sweep out of
  the jobs, so each job trains once and sweeps itself (`-m +experiment=ablate_topk`: one job;
  `... seed=0,1`: two), and refuses an `eval.*` sweep on the command line in one line, before
  anything is written (each value would train the same model again).

Nothing here imports torch at import time (Hydra instantiates the callback for every train command).
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

from hydra.experimental.callback import Callback as HydraCallback

EVAL_SWEEP_DIR = "eval_sweep"  # inside a train run: one evaluate job per swept value


def _sweep_values(key: str, value) -> list[str]:
    """The values of one sweep entry (`1,2,3,4`, `range(1,5)`, `choice(a,b)`) as override strings."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    override = OverridesParser.create().parse_overrides([f"{key}={value}"])[0]
    if override.is_sweep_override():
        return [str(v) for v in override.sweep_string_iterator()]
    return [override.get_value_element_as_str()]


def swept_keys(hydra_cfg) -> tuple[list[str], list[str]]:
    """The keys a multirun sweeps: (the sweeper's params, the command line's sweep overrides)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = [str(k) for k in ((hydra_cfg.get("sweeper") or {}).get("params") or {})]
    task = [str(o) for o in (hydra_cfg.get("overrides") or {}).get("task") or []]
    cli = [o.key_or_group for o in OverridesParser.create().parse_overrides(task)]
    sweeps = [o.is_sweep_override() for o in OverridesParser.create().parse_overrides(task)]
    return params, [k for k, swept in zip(cli, sweeps) if swept and k not in params]


def eval_sweep_jobs(hydra_cfg) -> list[list[str]]:
    """The jobs (each a list of `key=value` overrides) of a sweep that names only `eval.*` keys;
    [] when there is none or it sweeps anything else (that sweep is for `-m`)."""
    params = dict((hydra_cfg.get("sweeper") or {}).get("params") or {})
    if not params or not all(str(k).startswith("eval.") for k in params):
        return []
    axes = [[f"{k}={v}" for v in _sweep_values(str(k), value)] for k, value in params.items()]
    return [list(job) for job in itertools.product(*axes)]


def job_configs(cfg, jobs: list[list[str]], ckpt, sweep_dir: Path) -> list:
    """The evaluate config of each job: `ignav.evaluate`'s defaults, the train run's paths, sim,
    data and eval settings, the job's `eval.*` values, the checkpoint, no videos and no logger."""
    from omegaconf import OmegaConf, open_dict

    out = []
    for num, job in enumerate(jobs):
        job_cfg = _evaluate_defaults()
        with open_dict(job_cfg):
            for group in ("paths", "sim", "data", "eval"):
                job_cfg[group] = OmegaConf.create(OmegaConf.to_container(cfg[group], resolve=True))
            values = OmegaConf.from_dotlist([o.removeprefix("eval.") for o in job])
            job_cfg.eval = OmegaConf.merge(job_cfg.eval, values)
            job_cfg.paths.output_dir = str(sweep_dir / str(num))
            job_cfg.ckpt_path = None if ckpt is None else str(ckpt)
            job_cfg.experiment_name = cfg.get("experiment_name")
            job_cfg.logger = None
            job_cfg.video.num_episodes = 0
            job_cfg.progress = False
        out.append(job_cfg)
    return out


def _evaluate_defaults():
    """`ignav.evaluate`'s composed config (inside an app, from its config search path; called
    outside one, as tests call `ignav.training.run`, from the same conf/ that `ignav.train` reads)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import ignav.schema  # noqa: F401  (the structured config groups)
    from ignav import CONF_DIR

    if GlobalHydra.instance().is_initialized():
        return compose(config_name="evaluate")
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):  # what the apps read
        return compose(config_name="evaluate")


def run_eval_sweep(cfg, jobs: list[list[str]], ckpt, run_dir: Path) -> Path | None:
    """Evaluate `ckpt` once per job into `<run_dir>/eval_sweep/<n>/`, print one line per job, and
    write the sweep table and plot there; returns sweep.md (None when no job left results)."""
    import torch

    from ignav.eval.online import evaluate
    from ignav.eval.tables import write_sweep

    sweep_dir = Path(run_dir) / EVAL_SWEEP_DIR
    for job, job_cfg in zip(jobs, job_configs(cfg, jobs, ckpt, sweep_dir)):
        torch.manual_seed(int(job_cfg.eval.online.seed))
        result = evaluate(job_cfg, job_cfg.paths.output_dir, job)
        for label, rows in result["summaries"].items():
            o = rows[-1]
            print(
                f"online {' '.join(job)} {label}: Success {100 * o['success']:.1f}% "
                f"[{100 * o['success_ci_low']:.1f}, {100 * o['success_ci_high']:.1f}], "
                f"SPL {100 * o['spl']:.1f}% ({o['n']} test episodes)"
            )
    return write_sweep(sweep_dir)


def refusal(cli: list[str]) -> str | None:
    """Why a train multirun whose command line sweeps these keys is refused (None when it is not)."""
    evals = [k for k in cli if k.startswith("eval.")]
    if not evals:
        return None
    return (
        f"`ignav.train -m` sweeps {', '.join(evals)}, which changes no training: each value would "
        "train the same model again; sweep only training settings with -m, then evaluate each run "
        f"with `python -m ignav.evaluate -m ckpt_path=<run> {evals[0]}=...` (or train with an "
        "experiment that declares the sweep, e.g. +experiment=ablate_topk: it trains once and "
        "evaluates at each value)"
    )


class EvalSweepGuard(HydraCallback):
    """Hydra callback (conf/train.yaml) on a train multirun, before Hydra makes its sweep directory.

    An experiment's eval.*-only sweeper params are taken out of the multirun (so `-m
    +experiment=ablate_topk` is one job, and `-m +experiment=ablate_topk seed=0,1` two): each job
    trains once and runs that sweep itself (its own composed config still declares it). An eval.*
    sweep on the command line is refused in one line (exit status 2)."""

    def on_multirun_start(self, config, **kwargs) -> None:
        """Drop eval.*-only sweeper params; refuse a command-line eval.* sweep."""
        from omegaconf import open_dict, read_write

        params, cli = swept_keys(config.hydra)
        why = refusal(cli)
        if why is not None:
            print(f"error: {why}", file=sys.stderr)
            raise SystemExit(2)
        if params and all(k.startswith("eval.") for k in params):
            with read_write(config.hydra.sweeper), open_dict(config.hydra.sweeper):
                config.hydra.sweeper.params = None  # the jobs sweep them after training
