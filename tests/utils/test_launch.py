"""SLURM sweeps (`-m hydra/launcher=slurm`): the sbatch script submitit writes for N nodes × G devices,
and the one-line refusals of a sweep that cannot start (no `srun`, no plugin)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import submitit
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
from omegaconf import OmegaConf

import ignav.utils.launch as launch
from ignav.utils.instantiate import is_rank_zero
from tests.app_runner import run_app

CONF = Path(__file__).parents[2] / "conf"


class SubmittedError(Exception):
    """Raised in place of submitting: carries the sbatch script submitit would submit."""


def _sbatch(tmp_path: Path, monkeypatch, *overrides: str) -> str:
    """The sbatch text for a one-job sweep, through the plugin's own launch(): its mapping of the
    launcher config onto submitit's parameters and submitit's script, submitting nothing."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=["hydra/launcher=slurm", f"hydra.sweep.dir={tmp_path}/sweep", *overrides],
            return_hydra_config=True,
        )
    HydraConfig().set_config(cfg)
    params = OmegaConf.to_container(cfg.hydra.launcher, resolve=True)
    params.pop("_target_")
    launcher = SlurmLauncher(**params)
    launcher.config = cfg
    # submitit's SlurmExecutor refuses to start without `srun` on PATH.
    monkeypatch.setattr(submitit.SlurmExecutor, "affinity", classmethod(lambda cls: 2))

    def map_array(self, fn, *args):
        slurm = self._executor
        raise SubmittedError(slurm._make_submission_file_text(slurm._submitit_command_str, "uid"))

    monkeypatch.setattr(submitit.AutoExecutor, "map_array", map_array)
    with pytest.raises(SubmittedError) as submitted:
        launcher.launch([["seed=0"]], initial_job_idx=0)
    return str(submitted.value)


def _sbatch_options(text: str) -> dict[str, str]:
    return dict(re.findall(r"^#SBATCH --([\w-]+)(?:=(.*))?$", text, flags=re.M))


@pytest.mark.parametrize(("nodes", "gpus"), [(1, 1), (2, 4), (3, 8)])
def test_sbatch_asks_for_nodes_times_gpus(nodes, gpus, tmp_path, monkeypatch):
    text = _sbatch(
        tmp_path, monkeypatch, "trainer=ddp", "trainer.accelerator=gpu",
        f"trainer.devices={gpus}", f"trainer.num_nodes={nodes}", "hydra.launcher.partition=gpu",
    )  # fmt: skip
    options = _sbatch_options(text)
    assert options["nodes"] == str(nodes)  # follows trainer.num_nodes
    assert options["ntasks-per-node"] == str(gpus)  # one task per device, DDP's ranks
    assert options["gpus-per-node"] == str(gpus)
    assert options["partition"] == "gpu"
    assert options["time"] == "240" and options["cpus-per-task"] == "8"
    # Each task runs the job under srun (Lightning reads its rank from SLURM's variables).
    assert re.search(r"^srun --unbuffered .* -m submitit\.core\._submit ", text, flags=re.M)


def test_sbatch_of_a_cpu_job_asks_for_no_gpus(tmp_path, monkeypatch):
    options = _sbatch_options(
        _sbatch(
            tmp_path, monkeypatch, "trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2"
        )
    )
    assert options["nodes"] == "1" and options["ntasks-per-node"] == "2"
    assert "gpus-per-node" not in options


def _sweep(tmp_path: Path, launcher: str, env: dict | None = None):
    return run_app(
        "ignav.train", "-m", "+experiment=smoke", f"hydra/launcher={launcher}",
        f"hydra.sweep.dir={tmp_path}/sweep", f"paths.root_dir={tmp_path}/root",
        env=env,
    )  # fmt: skip


@pytest.mark.parametrize("launcher", ["slurm", "submitit_slurm"])
def test_a_sweep_without_srun_is_one_error_line(launcher, tmp_path):
    (tmp_path / "bin").mkdir()
    out = _sweep(tmp_path, launcher, env={"PATH": str(tmp_path / "bin")})
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines() == [
        f"error: hydra/launcher={launcher}: no `srun` on PATH, so this is not a SLURM node; start "
        "the sweep on the cluster's login node (or drop the launcher override to run the jobs here)"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bin"]  # no sweep folder, no data


@pytest.mark.parametrize("launcher", ["slurm", "submitit_slurm"])
def test_a_sweep_without_the_plugin_names_the_slurm_extra(launcher, tmp_path, monkeypatch):
    monkeypatch.setattr(launch, "_installed", lambda module: False)
    if launcher == "submitit_slurm":
        # As without the plugin: its own config is missing, and ignav's stands in for the name.
        store = ConfigStore.instance()
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            compose("train")  # Hydra has scanned the plugins: their configs are in the store
        launchers = store.repo["hydra"]["launcher"]
        monkeypatch.delitem(launchers, "submitit_slurm.yaml")
        launch.register_submitit_slurm()
        assert launchers["submitit_slurm.yaml"].provider == "ignav"
    out = _sweep(tmp_path, launcher)
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines() == [
        f"error: hydra/launcher={launcher} needs hydra-submitit-launcher, which the [slurm] extra "
        'installs: pip install -e ".[slurm]"'
    ]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("env", "zero"),
    [
        ({}, True),
        ({"SLURM_PROCID": "0", "SLURM_LOCALID": "0"}, True),
        ({"SLURM_PROCID": "5", "SLURM_LOCALID": "1"}, False),  # a SLURM task of a DDP job
        ({"LOCAL_RANK": "1"}, False),  # a rank Lightning's launcher started
        ({"NODE_RANK": "1", "LOCAL_RANK": "0"}, False),
    ],
)
def test_only_the_first_rank_is_rank_zero(env, zero, monkeypatch):
    for name in ("LOCAL_RANK", "NODE_RANK", "SLURM_PROCID", "SLURM_LOCALID"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    assert is_rank_zero() is zero


def test_the_launcher_check_answers_every_hook_hydra_calls(recwarn, tmp_path):
    # Hydra calls every hook of a callback in a run and warns of each one missing: a refused run
    # must show its one line and no warnings.
    out = run_app(
        "ignav.train", "+experiment=smoke", "trainer.max_epochs=0",
        f"hydra.run.dir={tmp_path}/run", f"paths.root_dir={tmp_path}/root",
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [out.stderr.strip()]
    assert out.stderr.startswith("error: trainer.max_epochs=0")
    assert not [w for w in recwarn if "LauncherCheck" in str(w.message)]
