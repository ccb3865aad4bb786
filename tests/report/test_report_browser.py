"""End to end: a smoke train run and its evaluation as a two-job k sweep, with the real apps; the
W&B runs hold the report's panels and are grouped by experiment and sweep; the report renders in
headless Chromium without script errors."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from app_runner import FAST_SIM, run_app

from ignav.report.wandb_panels import read_offline_run

ROOT = Path(__file__).resolve().parents[2]


def _run(args, root: Path):
    proc = run_app(*args, cwd=ROOT, env={"IGNAV_ROOT": root, "WANDB_MODE": "offline"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def smoke_results(tiny_data_dir, tmp_path_factory):
    """(train run, evaluate k-sweep dir, the apps' stdouts)."""
    tmp = tmp_path_factory.mktemp("report_e2e")
    data = [f"data.dir={tiny_data_dir}"]
    train = _run(["ignav.train", "+experiment=smoke", "logger=wandb", *data, *FAST_SIM, "build_data=false",
                  f"hydra.run.dir={tmp}/train"], tmp)  # fmt: skip
    sweep = _run(["ignav.evaluate", "-m", "data=smoke", *data, *FAST_SIM, "num_per_category=1",
                  "progress=false", "num_threads=1", f"ckpt_path={tmp}/train", "logger=wandb",
                  "baselines=[expert,random]", "video.num_episodes=1", "eval.sampling.k=1,3",
                  f"hydra.sweep.dir={tmp}/sweep"], tmp)  # fmt: skip
    return tmp / "train", tmp / "sweep", (train.stdout, sweep.stdout)


@pytest.mark.slow
def test_apps_print_the_report_command(smoke_results):
    train, sweep, (out_train, out_sweep) = smoke_results
    assert out_train.splitlines()[-1] == f"report: python -m ignav.report {train}"
    # Each job of a multirun points at the whole sweep.
    assert out_sweep.count(f"report: python -m ignav.report {sweep}\n") == 2


@pytest.mark.slow
def test_wandb_runs_hold_the_report_tables_and_plots(smoke_results):
    train, sweep, _ = smoke_results
    t = read_offline_run(train)
    assert {"report/table3", "report/offline_accuracy", "report/window_accuracy",
            "report/window_plot", "test/accuracy_table", "test/acc"} <= t["keys"]  # fmt: skip
    assert t["group"] == "smoke" and t["job_type"] == "train" and t["tags"] == {"smoke"}
    for job in ("0", "1"):
        e = read_offline_run(sweep / job)
        assert {"report/table2", "report/online", "report/taxonomy", "report/taxonomy_plot",
                "online/ours/success"} <= e["keys"]  # fmt: skip
        assert any(k.startswith("online/video/ours_") for k in e["keys"])
        assert any(k.startswith("online/path/ours_") for k in e["keys"])
        # Multirun jobs: grouped by experiment and sweep, named by job number and overrides.
        assert e["job_type"] == "evaluate" and e["group"] == f"evaluate/{sweep.name}"
        assert e["tags"] == {"evaluate", f"sweep:{sweep.name}"}
        assert e["name"] == f"{sweep.name}/{job} eval.sampling.k={(1, 3)[int(job)]}"


@pytest.mark.slow
def test_report_renders_in_headless_chromium(smoke_results, tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("chromium is not installed (.ci/run installs Debian's chromium package)")
    from PIL import Image

    train, sweep, _ = smoke_results
    page = tmp_path / "report.html"
    proc = _run(["ignav.report", str(train), str(sweep), "-o", str(page)], tmp_path)
    assert proc.stdout.splitlines()[-1] == f"report: {page} (3 results, 0 skipped)"
    flags = [browser, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
             "--enable-logging=stderr", "--v=0", "--window-size=1280,1600"]  # fmt: skip
    dom = subprocess.run([*flags, "--dump-dom", page.as_uri()], capture_output=True, text=True,
                         timeout=180)  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    # The in-page probe ran to the end and recorded no script error; Chromium logged no console line.
    status = re.search(r'<div id="report-status"([^>]*)>', dom.stdout)
    assert status and 'data-ready="1"' in status[1] and 'data-errors="0"' in status[1], status
    assert "CONSOLE" not in dom.stderr, dom.stderr[-2000:]
    table = dom.stdout[dom.stdout.index('<table id="runs-table">') :]
    table = table[: table.index("</table>")]
    assert table.count("<tr>") == 2 + 1 + 2 * 3  # 2 header rows, the train run, 3 agents x 2 jobs
    assert "eval.sampling.k" in table  # what the sweep varies
    for section in ("sweeps", "windows", "taxonomy", "media"):
        assert f'id="{section}"' in dom.stdout, section
    assert dom.stdout.count("data:image/gif;base64,") >= 2  # rollout videos of both jobs
    shot = tmp_path / "shot.png"
    proc = subprocess.run([*flags, f"--screenshot={shot}", page.as_uri()], capture_output=True,
                          text=True, timeout=180)  # fmt: skip
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    assert "CONSOLE" not in proc.stderr, proc.stderr[-2000:]
    img = Image.open(shot).convert("RGB")
    assert img.size == (1280, 1600)
    # Not a blank page: many colours (plots, table stripes, text), and plenty of non-white pixels.
    colours = img.getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > 200, len(colours or [])
    white = sum(count for count, rgb in colours if rgb == (255, 255, 255))
    assert white < 0.9 * img.size[0] * img.size[1]
