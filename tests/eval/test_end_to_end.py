"""A tiny trained checkpoint, end to end: train the smoke experiment with online eval, then evaluate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from app_runner import FAST_SIM, run_app

ROOT = Path(__file__).resolve().parents[2]


def _run(args, root: Path):
    return run_app(*args, cwd=ROOT, env={"IGNAV_ROOT": root, "WANDB_MODE": "offline"})


@pytest.mark.slow
def test_trained_smoke_checkpoint_evaluates(tmp_path, tiny_data_dir):
    data = [f"data.dir={tiny_data_dir}"]
    proc = _run(
        ["ignav.train", "+experiment=smoke", "logger=none", "callbacks=online_eval", *data,
         *FAST_SIM, "build_data=false",
         f"hydra.run.dir={tmp_path}/train"],
        tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    run_dir = tmp_path / "train"
    ckpt = torch.load(run_dir / "checkpoints" / "last.ckpt", weights_only=False)
    # Checkpoints are selected on online success, which the callback logged at validation.
    mc = next(v for k, v in ckpt["callbacks"].items() if k.startswith("ModelCheckpoint"))
    assert mc["monitor"] == "val/online_success" and mc["best_model_score"] is not None
    online = next(v for k, v in ckpt["callbacks"].items() if k.startswith("OnlineEvalCallback"))
    assert [h["epoch"] for h in online["history"]] == [0, 1]  # last.ckpt is the last epoch's
    assert float(mc["best_model_score"]) == max(h["success"] for h in online["history"])
    assert "val/online_succes" in proc.stdout  # shown in the progress bar / metrics

    proc = _run(
        ["ignav.evaluate", "data=smoke", *data, *FAST_SIM, "logger=none", "progress=false",
         f"ckpt_path={run_dir}",
         "baselines=[expert]", "video.num_episodes=1", f"hydra.run.dir={tmp_path}/eval"],
        tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "eval"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes_file"] == str(tiny_data_dir / "test.json.gz")  # the default
    assert set(summary["agents"]) == {"ours", "expert"}
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2 * summary["num_episodes"] == 2 * 6
    assert len(list((out / "videos").glob("*.gif"))) == 2
    assert len(list((out / "paths").glob("*.png"))) == 2
