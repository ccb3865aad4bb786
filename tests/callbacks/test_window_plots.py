"""Offline test report on a hand-built case: per-split accuracy, per-window accuracy, confusion, PNG."""

import csv
import math
from pathlib import Path

import lightning as L
import numpy as np
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from torch.utils.data import DataLoader

from ignav.callbacks.window_accuracy import WindowAccuracyReport
from ignav.data.windows import WindowDataset, WindowSampler, passthrough

CONF = str(Path(__file__).parents[2] / "conf")
T = 4
# (path_type, difficulty, expert labels); the policy always predicts MOVE_FORWARD (1).
TRAJ = [
    (0, 0, [1, 1, 1, 1, 2, 1, 1, 1, 0, 1]),  # straight/easy: windows 4/4, 3/4, 1/2
    (0, 0, [1, 3, 3, 1, 1, 1]),  # straight/easy: windows 2/4, 2/2
    (1, 2, [0, 0, 1]),  # curved/hard: window 1/3
]


class AlwaysForward(torch.nn.Module):
    """A policy that predicts MOVE_FORWARD everywhere."""

    def __init__(self):
        super().__init__()
        self.bias = torch.nn.Parameter(torch.tensor([0.0, 1.0, 0.0, 0.0]))

    def forward(self, goal, obs, prev_actions):
        return self.bias.expand(*prev_actions.shape, 4)


def _loader(D):
    labels = torch.tensor([a for *_, acts in TRAJ for a in acts])
    num_steps = np.array([len(acts) for *_, acts in TRAJ])
    episodes = {
        "frame_start": np.concatenate([[0], np.cumsum(num_steps)[:-1]]),
        "num_steps": num_steps,
        "path_type": np.array([p for p, _, _ in TRAJ]),
        "difficulty": np.array([d for _, d, _ in TRAJ]),
    }
    N, E = int(num_steps.sum()), len(TRAJ)
    ds = WindowDataset(
        torch.zeros(N, D), torch.zeros(E, D), labels, None, episodes, np.arange(E), T
    )
    sampler = WindowSampler(num_steps, T, "sequential")
    return DataLoader(ds, batch_size=2, sampler=sampler, collate_fn=passthrough)


def test_report_against_hand_built_case(tmp_path):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("train", overrides=["+experiment=smoke", f"datamodule.context_length={T}"])
    module = instantiate(cfg.model)
    module.policy = AlwaysForward()
    report = WindowAccuracyReport(str(tmp_path))
    trainer = L.Trainer(
        logger=False,
        callbacks=[report],
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
    )
    metrics = trainer.test(module, dataloaders=_loader(module.encoder.dim), verbose=False)[0]
    assert math.isclose(metrics["test/acc"], 13 / 19, rel_tol=1e-6)
    assert math.isclose(metrics["test/acc/straight_easy"], 12 / 16, rel_tol=1e-6)
    assert math.isclose(metrics["test/acc/curved_hard"], 1 / 3, rel_tol=1e-6)
    assert "test/acc/curved_easy" not in metrics  # no steps in that cell
    assert metrics["test/stop_recall"] == 0.0 and math.isnan(metrics["test/stop_precision"])

    rows = {
        (r["path_type"], r["difficulty"]): r
        for r in csv.DictReader(report.files["accuracy_csv"].read_text().splitlines())
    }
    assert math.isclose(float(rows["straight", "easy"]["accuracy"]), 0.75, abs_tol=1e-6)
    assert rows["straight", "easy"]["steps"] == "16" and rows["all", "all"]["steps"] == "19"
    md = report.files["accuracy_md"].read_text()
    assert "| straight | 75.0 | – | – | 75.0 |" in md
    assert "| curved | – | – | 33.3 | 33.3 |" in md

    win = list(csv.DictReader(report.files["window_csv"].read_text().splitlines()))
    se = {int(r["window_index"]): r for r in win if r["path_type"] == "straight"}
    assert math.isclose(float(se[0]["mean"]), 0.75) and math.isclose(
        float(se[0]["std"]), 0.5**0.5 / 2, abs_tol=1e-5
    )
    assert math.isclose(float(se[1]["mean"]), 0.875) and se[1]["trajectories"] == "2"
    assert math.isclose(float(se[2]["mean"]), 0.5) and se[2]["trajectories"] == "1"

    confusion = report.files["confusion_md"].read_text()
    assert "| STOP | 0 | 3 | 0 | 0 |" in confusion
    table = list(csv.reader(report.files["confusion_csv"].read_text().splitlines()))
    assert table[0][0] == "expert" and ["STOP", "0", "3", "0", "0"] in table
    figures = {r[0]: float(r[1]) for r in table if r[0].startswith("stop_")}
    assert figures["stop_recall"] == 0.0 and math.isnan(figures["stop_precision"])
    png = report.files["window_png"]
    assert (
        png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    )
