"""Hydra resolvers behind conf/hydra/default.yaml: a resumed run writes into its own run directory.

Importing this module registers `ignav_run_dir` and `ignav_output_subdir`; every app imports it
before `hydra.main` composes its config.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf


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
