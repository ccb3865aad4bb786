"""The report on a multirun written to the default folders (no `hydra.sweep.dir=`): Hydra records
the sweep directory as its `${...}` pattern, which must neither reach matplotlib nor group the jobs;
each run's `data.dir` is the run's own, not one resolved in the report's environment."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from app_runner import FAST_SIM, run_app

from ignav.report.plots import png_bytes, sweep_figure
from ignav.report.runs import discover, read_config, read_run

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def default_sweep(tiny_data_dir, tmp_path_factory):
    """(IGNAV_ROOT of the run, the sweep dir): `ignav.evaluate -m` with Hydra's default folders."""
    root = tmp_path_factory.mktemp("default_dirs") / "root"
    proc = run_app(
        "ignav.evaluate", "-m", "agent=random", f"episodes={tiny_data_dir}/test.json.gz",
        "logger=none", "progress=false", "num_threads=1", "video.num_episodes=0",
        "num_per_category=1", "eval.online.seed=0,1", *FAST_SIM,
        cwd=ROOT, env={"IGNAV_ROOT": root},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    (sweep,) = (root / "outputs" / "evaluate" / "multiruns").iterdir()
    recorded = yaml.safe_load((sweep / "0" / ".hydra" / "hydra.yaml").read_text())
    assert "${" in recorded["hydra"]["sweep"]["dir"]  # the case this file is about
    return root, sweep


def test_report_of_a_default_folder_sweep(default_sweep, tmp_path):
    root, sweep = default_sweep
    page = tmp_path / "report.html"
    # From another folder, under another IGNAV_ROOT: nothing of the runs may depend on those.
    proc = run_app("ignav.report", str(sweep), "-o", str(page), cwd=tmp_path,
                   env={"IGNAV_ROOT": tmp_path / "elsewhere"})  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.splitlines()[-1] == f"report: {page} (2 results, 0 skipped)"
    html = page.read_text()
    assert 'id="sweeps"' in html and "${" not in html
    found = discover([sweep]).runs
    assert {r.group for r in found} == {str(sweep.resolve())}  # one group: the real directory
    # data.dir as the run resolved it (its IGNAV_ROOT), not the report's.
    assert {r.config["data.dir"] for r in found} == {str(root / "data" / "quickstart")}


def test_a_run_without_its_resolved_config_names_no_guessed_paths(default_sweep, tmp_path):
    _, sweep = default_sweep
    job = tmp_path / "job"
    job.mkdir()
    (job / ".hydra").mkdir()
    (job / ".hydra" / "config.yaml").write_text(
        (sweep / "0" / ".hydra" / "config.yaml").read_text()
    )
    cfg = read_config(job)  # only the unresolved .hydra/config.yaml, as older evaluate runs have
    assert cfg["data.name"] == "quickstart" and cfg["task_name"] == "evaluate"
    assert "data.dir" not in cfg and "paths.root_dir" not in cfg
    assert read_run(sweep / "0").config["data.dir"] == str(sweep.parents[3] / "data" / "quickstart")


def test_plot_text_is_never_parsed_as_mathtext(default_sweep):
    _, sweep = default_sweep
    runs = discover([sweep]).runs
    for run in runs:
        run.online = {"$x$ ${a}": next(iter(run.online.values()))}
    fig = sweep_figure(runs, ["eval.online.seed"], "${paths.log_dir}/${now:%H}: swept $k")
    assert png_bytes(fig)[:4] == b"\x89PNG"
