"""SLURM sweeps: the launcher config's resolver, and a Hydra callback that refuses a sweep that
cannot start.

`python -m ignav.<app> -m hydra/launcher=slurm ...` hands the jobs to hydra-submitit-launcher. Two
things stop it before a job is submitted, and both used to end in a traceback after the sweep folder
was written: the plugin is missing (it comes with the `[slurm]` extra, not with `[dev]`), or there
is no `srun` (not a SLURM login node). `LauncherCheck.on_multirun_start` (conf/hydra/default.yaml)
runs after Hydra composed the config and before the sweeper writes anything; it turns either into
one `error:` line (exit 2). Without the plugin, its own config name `hydra/launcher=submitit_slurm`
would not even compose; this module gives that name a config that the check then refuses, naming
the extra. Importing this module (ignav.utils.run_dirs does, in every app) registers both.
"""

from __future__ import annotations

import importlib.util
import shutil
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from ignav.errors import IgnavError, exit_on_error

SUBMITIT_PLUGIN = "hydra_plugins.hydra_submitit_launcher"
SLURM_INSTALL = 'pip install -e ".[slurm]"'


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # a parent package is missing
        return False


def launcher_problem(cfg: DictConfig) -> str | None:
    """Why the configured Hydra launcher cannot start this multirun, or None when it can."""
    target = str(OmegaConf.select(cfg, "hydra.launcher._target_", default="") or "")
    if not target.startswith(SUBMITIT_PLUGIN):
        return None
    choice = OmegaConf.select(cfg, "hydra.runtime.choices", default={}).get("hydra/launcher")
    name = f"hydra/launcher={choice or target.rsplit('.', 1)[-1]}"
    if not (_installed(SUBMITIT_PLUGIN) and _installed("submitit")):
        return (
            f"{name} needs hydra-submitit-launcher, which the [slurm] extra installs: "
            f"{SLURM_INSTALL}"
        )
    if target.endswith(".SlurmLauncher") and shutil.which("srun") is None:
        return (
            f"{name}: no `srun` on PATH, so this is not a SLURM node; start the sweep on the "
            "cluster's login node (or drop the launcher override to run the jobs here)"
        )
    return None


def slurm_gpus_per_node(accelerator: Any, devices: Any) -> Any:
    """hydra.launcher.gpus_per_node (conf/hydra/launcher/slurm.yaml): the trainer's devices per
    node, none for a CPU job."""
    return None if str(accelerator) == "cpu" else devices


OmegaConf.register_new_resolver("ignav_slurm_gpus", slurm_gpus_per_node, replace=True)


def register_submitit_slurm() -> None:
    """Give `hydra/launcher=submitit_slurm` a config that LauncherCheck refuses, naming the extra
    (only where the plugin, which registers its own under that name, is missing)."""
    ConfigStore.instance().store(
        group="hydra/launcher",
        name="submitit_slurm",
        node={"_target_": f"{SUBMITIT_PLUGIN}.submitit_launcher.SlurmLauncher"},
        provider="ignav",
    )


if not _installed(SUBMITIT_PLUGIN):
    register_submitit_slurm()


class LauncherCheck(Callback):
    """Hydra callback: one `error:` line for a launcher that cannot start, before anything is
    written."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        problem = launcher_problem(config)
        if problem:
            with exit_on_error():
                raise IgnavError(problem)
