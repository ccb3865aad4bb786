"""Offline test report: accuracy per path type x difficulty, per window index, confusion, STOP P/R.

On `trainer.test` it accumulates, over every non-overlapping window of every test trajectory:
step-level action accuracy per path type x difficulty (the paper's Table 3), per-window accuracy by
window start index (mean and spread across trajectories; the paper's Figure 5: one panel per path
type, one line per difficulty), the action confusion matrix and STOP precision/recall. It writes them
into the run directory (Markdown + CSV + PNG) and logs them (scalars to every logger; table and image
to W&B when a WandbLogger is attached). `self.files` names what was written.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.loggers import WandbLogger
from torchmetrics.classification import MulticlassConfusionMatrix

from ignav.models.metrics import GroupAccuracy, WindowIndexAccuracy, stop_precision_recall
from ignav.report.wandb_panels import log_run_panels
from ignav.task import ACTION_NAMES, DIFFICULTIES, GROUPS, PATH_TYPES


def _pct(x: float) -> str:
    return "–" if math.isnan(x) else f"{100 * x:.1f}"


def accuracy_markdown(acc: torch.Tensor, total: torch.Tensor, overall: float) -> str:
    """Table 3 layout: path types as rows, difficulties as columns, accuracy in %."""
    acc, total = acc.view(len(PATH_TYPES), len(DIFFICULTIES)), total.view(len(PATH_TYPES), -1)
    lines = [
        "| path type | " + " | ".join(DIFFICULTIES) + " | all |",
        "|---" * (len(DIFFICULTIES) + 2) + "|",
    ]
    for i, pt in enumerate(PATH_TYPES):
        row_all = (acc[i] * total[i]).nansum() / total[i].sum()
        cells = [_pct(float(a)) for a in acc[i]] + [_pct(float(row_all))]
        lines.append(f"| {pt} | " + " | ".join(cells) + " |")
    col_all = [(acc[:, j] * total[:, j]).nansum() / total[:, j].sum() for j in range(acc.shape[1])]
    lines.append("| all | " + " | ".join(_pct(float(c)) for c in col_all) + f" | {_pct(overall)} |")
    return "\n".join(lines) + "\n"


class WindowAccuracyReport(L.Callback):
    """Write and log the offline test report at the end of `trainer.test`.

    Args:
        output_dir: run directory the files go into.
        plot: draw the per-window-index PNG.
    """

    def __init__(self, output_dir: str, plot: bool = True):
        self.output_dir, self.plot = Path(output_dir), plot
        self.files: dict[str, Path] = {}

    def on_test_epoch_start(self, trainer, pl_module) -> None:
        device = pl_module.device
        self.acc = GroupAccuracy(len(GROUPS)).to(device)
        self.windows = WindowIndexAccuracy().to(device)
        self.confusion = MulticlassConfusionMatrix(len(ACTION_NAMES), ignore_index=-1).to(device)

    def on_test_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0):
        preds, group, target, mask = (
            outputs["preds"],
            outputs["group"],
            batch["target"],
            batch["mask"],
        )
        self.acc.update(preds, target, mask, group)
        self.windows.update(preds, target, mask, group, batch["window_index"])
        self.confusion.update(preds[mask], target[mask])

    def on_test_epoch_end(self, trainer, pl_module) -> None:
        acc = self.acc.compute()
        windows = {k: v.cpu() for k, v in self.windows.compute().items()}
        confmat = self.confusion.compute().cpu()  # [true, pred]
        precision, recall = stop_precision_recall(confmat)
        pl_module.log("test/stop_precision", precision)
        pl_module.log("test/stop_recall", recall)
        if not trainer.is_global_zero:
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        groups, total = acc["groups"].cpu(), acc["total"].cpu()
        overall = float(acc["overall"])
        self._write_accuracy(groups, total, overall)
        self._write_windows(windows)
        self._write_confusion(confmat, precision, recall)
        if self.plot:
            self._plot(windows)
        self._log_wandb(trainer, groups, total)

    def _write_accuracy(self, groups, total, overall) -> None:
        md = self.output_dir / "test_accuracy.md"
        md.write_text(
            "# Offline action accuracy (%), non-overlapping windows, test split\n\n"
            + accuracy_markdown(groups, total, overall)
        )
        path = self.output_dir / "test_accuracy.csv"
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["path_type", "difficulty", "accuracy", "steps"])
            for name, a, n in zip(GROUPS, groups.tolist(), total.tolist()):
                pt, diff = name.split("_")
                w.writerow([pt, diff, f"{a:.6f}", n])
            w.writerow(["all", "all", f"{overall:.6f}", int(total.sum())])
        self.files.update(accuracy_md=md, accuracy_csv=path)

    def _write_windows(self, windows) -> None:
        path = self.output_dir / "test_window_accuracy.csv"
        mean, std, count = windows["mean"], windows["std"], windows["count"]
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["path_type", "difficulty", "window_index", "mean", "std", "trajectories"])
            for g in range(mean.shape[0]):
                pt, diff = GROUPS[g].split("_")
                for i in range(mean.shape[1]):
                    if count[g, i] > 0:
                        w.writerow(
                            [pt, diff, i, f"{mean[g, i]:.6f}", f"{std[g, i]:.6f}", int(count[g, i])]
                        )
        self.files["window_csv"] = path

    def _write_confusion(self, confmat, precision, recall) -> None:
        path = self.output_dir / "test_confusion.md"
        lines = [
            "# Action confusion matrix (rows: expert, columns: predicted), test split\n",
            "| expert \\ predicted | " + " | ".join(ACTION_NAMES) + " |",
            "|---" * (len(ACTION_NAMES) + 1) + "|",
        ]
        for i, name in enumerate(ACTION_NAMES):
            lines.append(f"| {name} | " + " | ".join(str(int(v)) for v in confmat[i]) + " |")
        lines.append(f"\nSTOP precision {_pct(precision)}%, recall {_pct(recall)}%\n")
        path.write_text("\n".join(lines))
        # The same figures for programs: one row per expert action, then STOP's precision and
        # recall at full precision (nan where undefined), so nothing has to parse the Markdown.
        csv_path = self.output_dir / "test_confusion.csv"
        with csv_path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["expert", *ACTION_NAMES])
            for i, name in enumerate(ACTION_NAMES):
                w.writerow([name, *(int(v) for v in confmat[i])])
            w.writerow(["stop_precision", f"{precision:.6f}"])
            w.writerow(["stop_recall", f"{recall:.6f}"])
        self.files.update(confusion_md=path, confusion_csv=csv_path)

    def _plot(self, windows) -> None:
        # Deferred: matplotlib is slow to import and only needed when a plot is drawn.
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator

        mean, std, count = windows["mean"], windows["std"], windows["count"]
        colors = ("tab:green", "tab:orange", "tab:red")  # one colour per difficulty in every panel
        fig, axes = plt.subplots(1, len(PATH_TYPES), figsize=(10, 4), sharey=True)
        for p, (ax, pt) in enumerate(zip(axes, PATH_TYPES)):
            for d, diff in enumerate(DIFFICULTIES):
                g = p * len(DIFFICULTIES) + d
                idx = torch.nonzero(count[g] > 0).flatten() if g < mean.shape[0] else []
                if len(idx) == 0:
                    continue
                m, s = mean[g, idx].numpy(), torch.nan_to_num(std[g, idx]).numpy()
                x = idx.numpy() + 1
                ax.plot(x, 100 * m, marker="o", color=colors[d], label=diff)
                ax.fill_between(x, 100 * (m - s), 100 * (m + s), color=colors[d], alpha=0.15)
            ax.set_title(f"{pt} paths")
            ax.set_xlabel("window index (non-overlapping windows of T steps)")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(title="difficulty", loc="lower left")
        axes[0].set_ylabel("action accuracy (%), mean ± std")
        axes[0].set_ylim(0, 100)
        fig.suptitle("Offline action accuracy per window index (test split)")
        fig.tight_layout()
        path = self.output_dir / "test_window_accuracy.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        self.files["window_png"] = path

    def _log_wandb(self, trainer, groups, total) -> None:
        for logger in trainer.loggers:
            if not isinstance(logger, WandbLogger):
                continue
            rows = [
                [*name.split("_"), float(a), int(n)]
                for name, a, n in zip(GROUPS, groups.tolist(), total.tolist())
            ]
            logger.log_table(
                "test/accuracy_table",
                columns=["path_type", "difficulty", "accuracy", "steps"],
                data=rows,
            )
            if "window_png" in self.files:
                logger.log_image("test/window_accuracy", images=[str(self.files["window_png"])])
            log_run_panels(logger.experiment, self.output_dir)  # the report's tables and plots
