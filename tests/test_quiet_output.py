"""Quiet by default: a collected split prints one summary line (its tables stay in the files, and
print with verbose=true); W&B starts silent unless verbose=true."""

from __future__ import annotations

from pathlib import Path

from app_runner import run_app
from omegaconf import OmegaConf

from ignav.utils.instantiate import make_loggers

ROOT = Path(__file__).parents[1]


def _collect(tmp_path, *extra):
    args = ("data=smoke", "split=test", "workers=1", "progress=true", f"paths.root_dir={tmp_path}")
    proc = run_app("ignav.collect", *args, *extra, f"hydra.run.dir={tmp_path}/run", cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_a_collected_split_prints_one_summary_line(tmp_path):
    out = _collect(tmp_path).splitlines()
    summary = tmp_path / "data" / "smoke" / "test_summary.md"
    assert [line for line in out if "|" in line] == []  # no Markdown table on the console
    (line,) = [line for line in out if line.startswith("test.zarr: ")]
    assert "6 episodes" in line and "expert success 100.0%" in line and line.endswith(str(summary))
    assert summary.read_text().count("\n| ") >= 10  # the tables are in the file
    # verbose=true: the tables themselves (the store is up to date: collect only re-summarises)
    out = _collect(tmp_path, "verbose=true")
    assert "| path type | difficulty | episodes |" in out and "| action | frames | share |" in out


def test_wandb_is_silent_unless_verbose(tmp_path):
    cfg = OmegaConf.create({"_target_": "lightning.pytorch.loggers.WandbLogger", "project": "t",
                            "save_dir": str(tmp_path), "offline": True})  # fmt: skip
    (quiet,) = make_loggers(cfg, tmp_path, job_type="train", config={"seed": 3})
    (loud,) = make_loggers(cfg, tmp_path, job_type="train", verbose=True)
    assert quiet._wandb_init["settings"].silent is True and "settings" not in loud._wandb_init
    assert quiet._wandb_init["config"] == {"seed": 3}
