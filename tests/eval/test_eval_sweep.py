"""`ignav.train +experiment=ablate_topk` trains once, then evaluates at each k (the sweep table and
plot in the run, read by the report); a train multirun never trains the same model per eval value;
W&B runs of train and evaluate carry the whole resolved config; `ignav.evaluate ckpt_path=<run>`
follows the run's dataset and names the command that builds its missing episodes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from app_runner import FAST_SIM, run_app

from ignav.report.runs import discover
from ignav.report.wandb_panels import read_offline_run

ROOT = Path(__file__).resolve().parents[2]
# +experiment=smoke's settings, spelled out (one experiment per command: this one is ablate_topk).
SMOKE = ("data=smoke", "encoder=tiny", "model=transformer_tiny", "datamodule.batch_size=4",
         "trainer.max_epochs=1", "trainer.num_sanity_val_steps=0", "build_data=false")  # fmt: skip


@pytest.fixture(scope="module")
def topk_run(tiny_data_dir, tmp_path_factory):
    """(train run dir, the app's result) of `ignav.train +experiment=ablate_topk` on the smoke data."""
    tmp = tmp_path_factory.mktemp("topk")
    proc = run_app(
        "ignav.train", "+experiment=ablate_topk", *SMOKE, f"data.dir={tiny_data_dir}",
        "logger=wandb", *FAST_SIM, f"hydra.run.dir={tmp}/run",
        cwd=ROOT, env={"IGNAV_ROOT": tmp, "WANDB_MODE": "offline"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return tmp / "run", proc


def test_ablate_topk_trains_once_then_evaluates_each_k(topk_run, tiny_data_dir):
    run, proc = topk_run
    assert len(list((run / "checkpoints").glob("epoch_*.ckpt"))) == 1  # one model
    sweep = run / "eval_sweep"
    table = (sweep / "sweep.md").read_text()
    for k in (1, 2, 3, 4):
        assert f"| eval.sampling.k={k} | ours |" in table, table
        summary = json.loads((sweep / str(k - 1) / "summary.json").read_text())
        assert summary["sampling"]["k"] == k
        assert summary["episodes_file"] == str(tiny_data_dir / "test.json.gz")  # the test split
        assert summary["agents_spec"][0]["checkpoint"].startswith(str(run / "checkpoints"))
        # the default recipe (goal=tracker): camera only at test, and the tables say so
        assert summary["goal_source"] == "tracker" and summary["stop"] == "tracking"
        assert any("camera only at test" in note for note in summary["notes"]), summary["notes"]
        assert f"online eval.sampling.k={k} ours: Success " in proc.stdout
    assert (sweep / "sweep.csv").is_file() and (sweep / "sweep_stops.png").is_file()
    assert f"eval_sweep_md : {sweep / 'sweep.md'}" in proc.stdout
    # The report reads the train run and its four evaluations, grouped as one sweep over k.
    found = discover([run]).runs
    assert sorted(r.kind for r in found) == ["evaluate"] * 4 + ["train"]
    assert {r.group for r in found if r.kind == "evaluate"} == {str(sweep)}


def test_train_output_is_quiet_by_default(topk_run):
    _, proc = topk_run
    out = proc.stdout + proc.stderr
    assert "Trainable params" not in out and "Total params" not in out  # no model summary
    assert "Test metric" not in out  # Lightning's test table: the run's test tables hold it


def test_train_wandb_run_carries_the_resolved_config(topk_run, tiny_data_dir):
    run, _ = topk_run
    config = read_offline_run(run)["config"]
    assert config["data"]["name"] == "smoke" and config["data"]["dir"] == str(tiny_data_dir)
    assert config["encoder"]["name"] == "tiny" and config["datamodule"]["batch_size"] == 4
    assert config["eval"]["sampling"]["k"] == 2 and config["eval"]["stop"] == "tracking"
    assert config["eval"]["goal_source"] == "tracker"  # the default goal=tracker
    assert config["model"]["inputs"] == ["goal_pose_in_view"]
    assert config["seed"] == 0 and config["eval"]["online"]["seed"] == 0
    assert config["trainer"]["max_epochs"] == 1 and config["experiment_name"] == "ablate_topk"
    assert "hydra" not in config


def test_evaluate_follows_the_checkpoints_dataset(topk_run, tiny_data_dir, tmp_path):
    run, _ = topk_run
    # IGNAV_ROOT holds no quickstart data: only the run's own data spec finds episodes.
    proc = run_app(
        "ignav.evaluate", f"ckpt_path={run}", "logger=wandb", "progress=false", "num_threads=1",
        "video.num_episodes=0", "num_per_category=1", *FAST_SIM, f"hydra.run.dir={tmp_path}/ev",
        cwd=ROOT, env={"IGNAV_ROOT": tmp_path, "WANDB_MODE": "offline"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "ev" / "summary.json").read_text())
    assert summary["episodes_file"] == str(tiny_data_dir / "test.json.gz")
    saved = yaml.safe_load((tmp_path / "ev" / "config.yaml").read_text())
    assert saved["data"]["name"] == "smoke" and saved["task_name"] == "evaluate"
    config = read_offline_run(tmp_path / "ev")["config"]
    # it follows the run's eval.goal_source and eval.stop (the default goal=tracker)
    assert config["data"]["name"] == "smoke" and config["eval"]["stop"] == "tracking"
    assert config["eval"]["goal_source"] == "tracker"
    assert config["eval"]["online"]["seed"] == 0 and config["ckpt_path"] == str(run)
    assert config["checkpoint"]["ours"].startswith(str(run / "checkpoints"))
    assert config["train"]["encoder"]["name"] == "tiny" and config["train"]["seed"] == 0


def test_evaluate_names_the_command_that_builds_the_runs_missing_episodes(topk_run, tmp_path):
    run, _ = topk_run
    moved = tmp_path / "moved_run"  # a run whose dataset is gone
    shutil.copytree(run, moved, ignore=shutil.ignore_patterns("wandb", "eval_sweep"))
    cfg = yaml.safe_load((moved / "config.yaml").read_text())
    cfg["data"]["dir"] = str(tmp_path / "gone" / "smoke")
    (moved / "config.yaml").write_text(yaml.safe_dump(cfg))
    args = (f"ckpt_path={moved}", "logger=none", "progress=false", f"hydra.run.dir={tmp_path}/ev")
    proc = run_app("ignav.evaluate", *args, cwd=ROOT, env={"IGNAV_ROOT": tmp_path})
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr[-3000:]
    assert proc.stderr.startswith(f"error: episode file {tmp_path}/gone/smoke/test.json.gz ")
    assert (
        f"`python -m ignav.collect data=smoke split=test data.dir={tmp_path}/gone/smoke`"
        in proc.stderr
    )
    assert not (tmp_path / "ev").exists()
    # data= given: that dataset, whatever the checkpoint was trained on.
    proc = run_app(
        "ignav.evaluate", *args, "data=quickstart", cwd=ROOT, env={"IGNAV_ROOT": tmp_path}
    )
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert f"error: episode file {tmp_path}/data/quickstart/test.json.gz " in proc.stderr
    assert "`python -m ignav.collect data=quickstart split=test`" in proc.stderr


def test_a_train_multirun_trains_each_model_once(tiny_data_dir, tmp_path):
    # The experiment's eval.* sweep leaves the multirun: one job, which trains once and sweeps k.
    proc = run_app(
        "ignav.train", "-m", "+experiment=ablate_topk", *SMOKE, f"data.dir={tiny_data_dir}",
        "logger=none", *FAST_SIM, f"hydra.sweep.dir={tmp_path}/sweep",
        cwd=ROOT, env={"IGNAV_ROOT": tmp_path},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    assert jobs == ["0"]
    assert "| eval.sampling.k=4 | ours |" in (tmp_path / "sweep/0/eval_sweep/sweep.md").read_text()
    # An eval.* sweep on the command line would train one model per value: refused, nothing made.
    proc = run_app(
        "ignav.train", "-m", "+experiment=smoke", "eval.sampling.k=1,2", "logger=none",
        f"hydra.sweep.dir={tmp_path}/refused", cwd=ROOT, env={"IGNAV_ROOT": tmp_path},
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("error: `ignav.train -m` sweeps eval.sampling.k, ")
    assert not (tmp_path / "refused").exists()
