"""ignav.train end to end on the smoke dataset: fit+test outputs, resume equivalence, experiments,
bad input, DDP on CPU, multirun with the basic and joblib launchers."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from app_runner import run_app
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig

from ignav.errors import IgnavError
from ignav.training import resume_config, run

ROOT = Path(__file__).parents[1]
CONF = str(ROOT / "conf")
EXPERIMENTS = sorted(p.stem for p in (ROOT / "conf/experiment").glob("*.yaml"))


@pytest.fixture(scope="session")
def smoke_dir(tiny_data_dir):
    """The smoke dataset with tiny-encoder features (tests/conftest.py)."""
    return tiny_data_dir


def _cfg(run_dir, *overrides, experiment="smoke", data_dir=None):
    extra = [f"data.dir={data_dir}", "build_data=false"] if data_dir else []
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[f"+experiment={experiment}", "logger=none", *extra, *overrides],
            return_hydra_config=True,
        )
    HydraConfig().set_config(cfg)
    cfg.paths.output_dir = str(run_dir)
    del cfg.hydra
    return cfg


def _weights(ckpt: Path) -> dict:
    return torch.load(ckpt, weights_only=True)["state_dict"]


def test_fit_and_test_write_the_run_directory(smoke_dir, tmp_path):
    # With the goal-distance head: its targets come from the scenes, its report sits beside the
    # window-accuracy one (the model without it is what every other training test runs).
    cache = tmp_path / "cache"
    result = run(
        _cfg(
            tmp_path / "run", "logger=csv", "model.distance_weight=0.5",
            f"datamodule.distance_cache_dir={cache}", data_dir=smoke_dir,
        )
    )  # fmt: skip
    run_dir = tmp_path / "run"
    assert (run_dir / "config.yaml").is_file() and (run_dir / "checkpoints/last.ckpt").is_file()
    for name in (
        "test_accuracy.md",
        "test_accuracy.csv",
        "test_window_accuracy.png",
        "test_confusion.csv",
    ):
        assert (run_dir / name).is_file(), name
    for name in ("test_distance.md", "test_distance.csv", "test_distance_calibration.png"):
        assert (run_dir / name).is_file(), name
    assert "| hard |" in (run_dir / "test_distance.md").read_text()
    assert 0 <= result["test_metrics"]["test/distance_mae/all"] < 20
    assert any(
        k.startswith("policy.distance.") for k in _weights(run_dir / "checkpoints/last.ckpt")
    )
    assert len(list(cache.glob("goal_distance-*.npy"))) == 3  # train, val, test
    assert 0.0 <= result["test_acc"] <= 1.0 and 0.0 < result["constant_acc"] < 1.0
    assert "| straight |" in (run_dir / "test_accuracy.md").read_text()
    assert not [k for k in _weights(run_dir / "checkpoints/last.ckpt") if k.startswith("encoder.")]


@pytest.mark.slow
def test_resume_gives_the_same_weights_as_an_uninterrupted_run(smoke_dir, tmp_path):
    run(_cfg(tmp_path / "a", "trainer.max_epochs=2", "test=false", data_dir=smoke_dir))
    b_cfg = _cfg(tmp_path / "b", "trainer.max_epochs=1", "test=false", "logger=wandb")
    b_cfg.data.dir, b_cfg.build_data = str(smoke_dir), False
    run(b_cfg)
    ckpt = tmp_path / "b/checkpoints/last.ckpt"
    assert torch.load(ckpt, weights_only=True)["epoch"] == 0
    run_id = (tmp_path / "b/wandb_id.txt").read_text().strip()
    cfg = _cfg(tmp_path / "elsewhere", f"ckpt_path={ckpt}", data_dir=smoke_dir)
    cfg = resume_config(cfg, [f"ckpt_path={ckpt}", "trainer.max_epochs=2", "test=false"])
    assert cfg.paths.output_dir == str(tmp_path / "b")  # the same run directory
    run(cfg)
    # The same W&B run continues: both sessions log under the id kept in the run directory.
    wandb_runs = list((tmp_path / "b/wandb").glob("offline-run-*"))
    # (W&B names a session's folder by its start second and the run id, adding "-1" when a session
    # of the same run started in the same second.)
    named = re.compile(rf"offline-run-\d{{8}}_\d{{6}}-{re.escape(run_id)}(-\d+)?")
    assert len(wandb_runs) == 2 and all(named.fullmatch(p.name) for p in wandb_runs), wandb_runs
    a = torch.load(tmp_path / "a/checkpoints/last.ckpt", weights_only=True)
    b = torch.load(ckpt, weights_only=True)
    assert a["epoch"] == b["epoch"] == 1 and a["global_step"] == b["global_step"]
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k


def test_resume_refuses_group_changes_and_other_model_shapes(smoke_dir, tmp_path):
    run(_cfg(tmp_path / "r", "trainer.max_epochs=1", "test=false", data_dir=smoke_dir))
    ckpt = tmp_path / "r/checkpoints/last.ckpt"
    cfg = _cfg(tmp_path / "x", f"ckpt_path={ckpt}", data_dir=smoke_dir)
    with pytest.raises(IgnavError, match="cannot change config group"):
        resume_config(cfg, ["model=gru"])
    cfg = resume_config(cfg, ["trainer.max_epochs=2", "model.policy.d_model=64"])
    with pytest.raises(IgnavError, match="does not match the configured model"):
        run(cfg)


def test_nan_loss_stops_with_a_clear_message_and_keeps_the_last_checkpoint(
    smoke_dir, tmp_path, monkeypatch
):
    run(_cfg(tmp_path / "n", "trainer.max_epochs=1", "test=false", data_dir=smoke_dir))
    ckpt = tmp_path / "n/checkpoints/last.ckpt"
    before = _weights(ckpt)
    from ignav.data.windows import WindowDataset

    real = WindowDataset.__getitems__

    def poisoned(self, keys):
        batch = real(self, keys)
        batch["obs"][:] = float("nan")
        return batch

    monkeypatch.setattr(WindowDataset, "__getitems__", poisoned)
    cfg = resume_config(
        _cfg(tmp_path / "n", f"ckpt_path={ckpt}", data_dir=smoke_dir),
        ["trainer.max_epochs=2", "trainer.num_sanity_val_steps=0"],
    )
    with pytest.raises(IgnavError, match=r"loss became nan.*last\.ckpt"):
        run(cfg)
    after = _weights(ckpt)
    assert all(torch.equal(before[k], after[k]) for k in before)


@pytest.mark.slow
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_runs_a_training_step(experiment, smoke_dir, tmp_path):
    # The smoke data caches tiny features; end-to-end experiments train their own encoder on images.
    encoder = [] if experiment.startswith("e2e_") else ["encoder=tiny"]
    cfg = _cfg(
        tmp_path / experiment,
        *encoder,
        "trainer.max_steps=1",
        "trainer.limit_val_batches=1",
        "trainer.num_sanity_val_steps=0",
        "test=false",
        experiment=experiment,
        data_dir=smoke_dir,
    )
    result = run(cfg)
    assert result["last_ckpt"] and Path(result["last_ckpt"]).is_file()


def _cli(*args, timeout=600, cwd=ROOT):
    env = {**os.environ, "WANDB_MODE": "offline", "PYTHONUNBUFFERED": "1"}
    return subprocess.run(
        [sys.executable, "-m", "ignav.train", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=env,
    )


def _in_process(*args):
    return run_app("ignav.train", *args, cwd=ROOT, env={"WANDB_MODE": "offline"})


def test_bad_input_gives_clear_errors_without_tracebacks(tmp_path):
    out = _in_process("+experiment=nope", f"hydra.run.dir={tmp_path}/a")
    assert out.returncode != 0 and "experiment/nope" in out.stderr
    assert "Traceback" not in out.stderr
    out = _in_process("ckpt_path=/no/such/last.ckpt", f"hydra.run.dir={tmp_path}/b")
    assert out.returncode == 2 and "error: ckpt_path=/no/such/last.ckpt" in out.stderr
    assert "Traceback" not in out.stderr
    out = _in_process(
        "+experiment=smoke",
        "datamodule.path_types=[diagonal]",
        "build_data=false",
        f"hydra.run.dir={tmp_path}/c",
    )
    assert out.returncode == 2 and "error: datamodule.path_types" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.slow
def test_ddp_on_cpu_with_two_processes(smoke_dir, tmp_path):
    out = _cli(
        "+experiment=smoke",
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.devices=2",
        "logger=none",
        f"data.dir={smoke_dir}",
        "build_data=false",
        f"hydra.run.dir={tmp_path}",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "checkpoints/last.ckpt").is_file()
    assert "test accuracy" in out.stdout
    assert "sync_dist" not in out.stderr  # epoch-level logs say they are synced (no warnings)
    assert _weights(tmp_path / "checkpoints/last.ckpt")["policy.pos_emb"].isfinite().all()


@pytest.mark.slow
def test_multirun_one_wandb_run_per_job(smoke_dir, tmp_path):
    # Hydra's default launcher runs the jobs in one process: the case where a W&B run could leak into
    # the next job. (The joblib launcher's config is composed in test_configs.py.)
    out = _in_process(
        "-m",
        "+experiment=smoke",
        "datamodule.context_length=2,4",
        "logger=wandb",
        "trainer.max_epochs=1",
        f"data.dir={smoke_dir}",
        "build_data=false",
        f"hydra.sweep.dir={tmp_path}",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    ids = []
    for job in ("0", "1"):
        job_dir = tmp_path / job
        assert (job_dir / "checkpoints/last.ckpt").is_file() and (job_dir / "config.yaml").is_file()
        run_id = (job_dir / "wandb_id.txt").read_text().strip()
        assert list((job_dir / "wandb").glob(f"offline-run-*-{run_id}"))
        ids.append(run_id)
    assert ids[0] != ids[1]


@pytest.mark.parametrize(
    ("override", "ok"),
    [
        ("trainer.max_epochs=abc", False),
        ("trainer.gradient_clip_val=big", False),
        ("trainer.precision=17", False),
        ("trainer.devices=auto", True),
        ("trainer.limit_val_batches=0.5", True),
        ("trainer=ddp", True),
    ],
)
def test_trainer_values_are_type_checked(override, ok, tmp_path):
    from ignav.utils.instantiate import check_trainer_config

    cfg = _cfg(tmp_path, override)
    if ok:
        check_trainer_config(cfg.trainer)
    else:
        with pytest.raises(IgnavError, match="is not a valid value"):
            check_trainer_config(cfg.trainer)
