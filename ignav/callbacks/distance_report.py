"""Offline test report of the goal-distance head: error per difficulty and a calibration plot.

Only for a model with the head (its test steps return `distance`, the batches carry the true
`goal_distance`); otherwise it does nothing. Over every real step of every non-overlapping test
window it writes, beside the window-accuracy report: `test_distance.md` / `.csv` (mean absolute error
in metres per difficulty, the median, and the same for steps within 2 m of the goal, where stopping is
decided) and `test_distance_calibration.png` (predicted against true distance: mean and 10-90%
band per bin of true distance, with the identity line). The MAE per difficulty is also logged.
"""

from __future__ import annotations

import csv
from pathlib import Path

import lightning as L
import numpy as np
import torch

from ignav.task import DIFFICULTIES

NEAR = 2.0  # m: the "near the goal" rows of the table
BIN = 0.5  # m: the calibration plot's bins of true distance


def distance_errors(pred, true, difficulty) -> list[dict]:
    """Rows {difficulty, steps, mae, median_ae, near_steps, near_mae} per difficulty and "all"."""
    pred, true, difficulty = (np.asarray(x) for x in (pred, true, difficulty))
    err = np.abs(pred - true)
    rows = []
    for name in (*DIFFICULTIES, "all"):
        sel = np.ones(len(err), bool) if name == "all" else difficulty == DIFFICULTIES.index(name)
        near = sel & (true < NEAR)
        rows.append(
            {
                "difficulty": name,
                "steps": int(sel.sum()),
                "mae": float(err[sel].mean()) if sel.any() else float("nan"),
                "median_ae": float(np.median(err[sel])) if sel.any() else float("nan"),
                "near_steps": int(near.sum()),
                "near_mae": float(err[near].mean()) if near.any() else float("nan"),
            }
        )
    return rows


def distance_markdown(rows: list[dict]) -> str:
    """The rows of `distance_errors` as a markdown table (metres)."""
    lines = [
        "| difficulty | steps | MAE (m) | median AE (m) | steps < 2 m | MAE < 2 m (m) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['difficulty']} | {r['steps']} | {r['mae']:.3f} | {r['median_ae']:.3f} | "
            f"{r['near_steps']} | {r['near_mae']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def plot_calibration(path: Path, pred, true, difficulty) -> Path:
    """Predicted vs true distance per difficulty: bin means, 10-90% bands, the identity line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pred, true, difficulty = (np.asarray(x) for x in (pred, true, difficulty))
    colors = ("tab:green", "tab:orange", "tab:red")
    fig, ax = plt.subplots(figsize=(5.5, 5))
    top = float(max(true.max(initial=1.0), 1.0))
    for d, name in enumerate(DIFFICULTIES):
        sel = difficulty == d
        if not sel.any():
            continue
        bins = np.floor(true[sel] / BIN).astype(int)
        xs, ms, lo, hi = [], [], [], []
        for b in np.unique(bins):
            p = pred[sel][bins == b]
            if len(p) < 3:
                continue
            xs.append((b + 0.5) * BIN)
            ms.append(p.mean())
            lo.append(np.percentile(p, 10))
            hi.append(np.percentile(p, 90))
        if xs:
            ax.plot(xs, ms, marker="o", ms=3, color=colors[d], label=name)
            ax.fill_between(xs, lo, hi, color=colors[d], alpha=0.15)
    ax.plot([0, top], [0, top], color="grey", ls="--", lw=1, label="ideal")
    ax.set_xlabel("true geodesic distance to the goal (m)")
    ax.set_ylabel("predicted distance (m): mean, 10-90%")
    ax.set_title("Goal-distance head calibration (test split)")
    ax.grid(alpha=0.3)
    ax.legend(title="difficulty", loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


class DistanceReport(L.Callback):
    """Write the goal-distance head's test report (nothing for a model without the head).

    Args:
        output_dir: run directory the files go into.
        plot: draw the calibration PNG.
    """

    def __init__(self, output_dir: str, plot: bool = True):
        self.output_dir, self.plot = Path(output_dir), plot
        self.files: dict[str, Path] = {}

    def on_test_epoch_start(self, trainer, pl_module) -> None:
        self._parts: list[tuple[torch.Tensor, ...]] = []

    def on_test_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0):
        if not isinstance(outputs, dict) or "distance" not in outputs:
            return
        mask = batch["mask"] & torch.isfinite(batch["goal_distance"])
        diff = batch["difficulty"][:, None].expand_as(mask)
        self._parts.append(
            tuple(
                x[mask].detach().float().cpu()
                for x in (outputs["distance"], batch["goal_distance"], diff)
            )
        )

    def on_test_epoch_end(self, trainer, pl_module) -> None:
        if not self._parts:
            return
        pred, true, diff = (torch.cat(p).numpy() for p in zip(*self._parts))
        diff = diff.astype(np.int64)
        rows = distance_errors(pred, true, diff)
        for r in rows:
            pl_module.log(f"test/distance_mae/{r['difficulty']}", r["mae"])
        if not trainer.is_global_zero:
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        md = self.output_dir / "test_distance.md"
        md.write_text(
            "# Goal-distance head, absolute error (m), non-overlapping windows, test split\n\n"
            + distance_markdown(rows)
        )
        path = self.output_dir / "test_distance.csv"
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        self.files.update(distance_md=md, distance_csv=path)
        if self.plot:
            png = self.output_dir / "test_distance_calibration.png"
            self.files["distance_png"] = plot_calibration(png, pred, true, diff)
