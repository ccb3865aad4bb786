"""Hydra resolvers behind conf/hydra/default.yaml: a resumed run writes into its own run directory.

Importing this module registers `ignav_run_dir` and `ignav_output_subdir`; every app imports it
before `hydra.main` composes its config. `discard_refused_run_dir` removes the run directory that
Hydra made for a command the app then refused.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

import ignav.utils.launch  # noqa: F401  (registers the SLURM launcher's resolver)


def run_dir_of(ckpt_path, default: str) -> str:
    """hydra.run.dir: the run directory of `<run>` or `<run>/checkpoints/x.ckpt`, else `default`."""
    if ckpt_path in (None, "", "null"):
        return default
    path = Path(str(ckpt_path)).expanduser().resolve()
    run = (
        path if path.is_dir() else path.parent.parent
    )  # a run directory, or <run>/checkpoints/x.ckpt
    return str(run) if (run / "config.yaml").is_file() else default


def output_subdir_of(ckpt_path, stamp: str) -> str:
    """hydra.output_subdir: a resume keeps the run's original .hydra/ files and adds its own."""
    fresh = run_dir_of(ckpt_path, "") == ""
    return ".hydra" if fresh else f".hydra/resume-{stamp}"


OmegaConf.register_new_resolver("ignav_run_dir", run_dir_of, replace=True)
OmegaConf.register_new_resolver("ignav_output_subdir", output_subdir_of, replace=True)


HYDRA_START_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}  # what Hydra writes in .hydra/


def discard_refused_run_dir() -> None:
    """Remove this Hydra job's run directory when it holds only what Hydra wrote as the job
    started (`.hydra/` with its three files, and `<task>.log`): a refused command leaves nothing
    behind. A directory with anything else in it (a resumed run's, or one the job had begun to
    fill) is left as it is. Outside a Hydra job, nothing happens."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return
    run = Path(HydraConfig.get().runtime.output_dir)
    log = f"{HydraConfig.get().job.name}.log"
    hydra_dir = run / ".hydra"
    entries = {p.name for p in run.iterdir()} if run.is_dir() else set()
    if not entries <= {".hydra", log} or not hydra_dir.is_dir():
        return
    if not {p.name for p in hydra_dir.iterdir()} <= HYDRA_START_FILES:
        return
    for f in hydra_dir.iterdir():
        f.unlink()
    hydra_dir.rmdir()
    (run / log).unlink(missing_ok=True)
    run.rmdir()
