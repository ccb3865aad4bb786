"""W&B panels: the report's tables and plots land in an offline W&B run; multirun jobs are grouped."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf
from report_fixtures import write_eval_run, write_train_run

from ignav.errors import IgnavError
from ignav.report.wandb_panels import log_run_panels, read_offline_run, wandb_identity

TRAIN_KEYS = {"report/table3", "report/offline_accuracy", "report/window_accuracy",
              "report/window_plot"}  # fmt: skip
EVAL_KEYS = {"report/table2", "report/online", "report/taxonomy", "report/taxonomy_plot"}


def test_panels_of_a_train_and_an_evaluate_run_are_in_the_offline_run_files(tmp_path):
    import wandb

    train = write_train_run(tmp_path / "train")
    evaluate = write_eval_run(tmp_path / "eval")
    run = wandb.init(mode="offline", dir=str(tmp_path), project="ignav", group="g", job_type="t")
    try:
        assert set(log_run_panels(run, train)) == TRAIN_KEYS
        assert set(log_run_panels(run, evaluate)) == EVAL_KEYS
        # An interrupted run logs nothing (and says so in the log), it does not fail the job.
        assert log_run_panels(run, write_train_run(tmp_path / "x", complete=False)) == []
    finally:
        wandb.finish()
        wandb.teardown()  # stop the W&B service: its run files are complete on disk
    held = read_offline_run(tmp_path)
    assert held["keys"] >= TRAIN_KEYS | EVAL_KEYS
    assert held["group"] == "g" and held["job_type"] == "t"
    assert any(f.startswith("media/table/report/table2") for f in held["files"])
    assert any(f.startswith("media/images/report/taxonomy_plot") for f in held["files"])


def test_reading_a_directory_without_offline_runs_is_a_clear_error(tmp_path):
    with pytest.raises(IgnavError, match="no offline W&B run"):
        read_offline_run(tmp_path)


def _hydra(mode: str, sweep_dir: Path):
    return OmegaConf.create(
        {"mode": mode, "sweep": {"dir": str(sweep_dir)}, "job": {"num": 3},
         "overrides": {"task": ["data.dir=/d", "+experiment=ablate_topk", "seed=2",
                                "baselines=[expert,random]", 'label="a,b"', "eval.sampling.k=4"]}}
    )  # fmt: skip


def test_multirun_jobs_are_grouped_by_experiment_and_sweep(tmp_path):
    sweep = tmp_path / "2026-01-02_03-04-05"
    sweep.mkdir()
    # What Hydra writes at the start of a multirun: the sweep's overrides and sweeper params.
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task:\n    - data.dir=/d\n    - +experiment=ablate_topk\n"
        "    - seed=1,2\n    - baselines=[expert,random]\n    - 'label=\"a,b\"'\n  sweeper:\n    params:\n      eval.sampling.k: 1,2,3,4\n"
    )
    got = wandb_identity("ablate_topk", _hydra("RunMode.MULTIRUN", sweep))
    assert got == {
        "group": "ablate_topk/2026-01-02_03-04-05",
        "tags": ["ablate_topk", "sweep:2026-01-02_03-04-05"],
        "name": "2026-01-02_03-04-05/3 seed=2,eval.sampling.k=4",
    }
    single = wandb_identity("smoke", _hydra("RunMode.RUN", sweep))
    assert single == {"group": "smoke", "tags": ["smoke"]}
    assert wandb_identity(None, _hydra("RUN", sweep))["group"] == "default"


def test_offline_reader_handles_records_across_blocks(tmp_path):
    # Enough logged rows to span several 32 KiB blocks of the .wandb log.
    import wandb

    run = wandb.init(mode="offline", dir=str(tmp_path), project="ignav")
    try:
        for i in range(300):
            run.log({f"metric/{i % 7}": float(i), "text": "x" * 400})
    finally:
        wandb.finish()
        wandb.teardown()  # stop the W&B service: its run files are complete on disk
    files = list(Path(tmp_path).glob("**/offline-run-*/*.wandb"))
    assert files and files[0].stat().st_size > 3 * 32768
    assert {f"metric/{j}" for j in range(7)} <= read_offline_run(tmp_path)["keys"]
