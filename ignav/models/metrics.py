"""Offline metrics as torchmetrics: action accuracy per group and per window index, STOP precision/recall.

A "group" is one path type x difficulty cell, coded path_type * len(DIFFICULTIES) + difficulty
(ignav.task.GROUPS order). Padded steps carry mask=False and count nowhere. States are sums or
concatenations, so they reduce correctly across DDP processes. Used by the LightningModule and by the
offline test report (ignav.callbacks.window_accuracy).
"""

from __future__ import annotations

import torch
from torchmetrics import Metric

from ignav.task import STOP


class GroupAccuracy(Metric):
    """Step-level action accuracy per group, accumulated over all (masked) steps of all windows."""

    full_state_update = False

    def __init__(self, num_groups: int, **kwargs):
        super().__init__(**kwargs)
        self.num_groups = num_groups
        self.add_state("correct", torch.zeros(num_groups, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("total", torch.zeros(num_groups, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, preds, target, mask, group) -> None:
        """preds/target/mask [B,T], group [B]."""
        hit = ((preds == target) & mask).sum(dim=1)  # [B]
        self.correct.index_add_(0, group, hit.long())
        self.total.index_add_(0, group, mask.sum(dim=1).long())

    def compute(self) -> dict[str, torch.Tensor]:
        """groups: accuracy per group [G] (nan where no steps), total: steps [G], overall: scalar."""
        return {
            "groups": self.correct.double() / self.total.double(),
            "total": self.total.clone(),
            "overall": self.correct.sum().double() / self.total.sum().double(),
        }


class WindowIndexAccuracy(Metric):
    """Per-window accuracy keyed by (group, window index): mean and spread across trajectories."""

    full_state_update = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_state("group", [], dist_reduce_fx="cat")
        self.add_state("window_index", [], dist_reduce_fx="cat")
        self.add_state("accuracy", [], dist_reduce_fx="cat")

    def update(self, preds, target, mask, group, window_index) -> None:
        """preds/target/mask [B,T], group/window_index [B]; one accuracy per window."""
        steps = mask.sum(dim=1)
        keep = steps > 0
        hit = ((preds == target) & mask).sum(dim=1)
        self.group.append(group[keep])
        self.window_index.append(window_index[keep])
        self.accuracy.append(hit[keep].double() / steps[keep].double())

    def compute(self) -> dict[str, torch.Tensor]:
        """mean/std/count [G, W] over windows with that index (std nan below 2 windows)."""
        # Cast back: torchmetrics may hand list states over as floating tensors.
        group, index = _cat(self.group).long(), _cat(self.window_index).long()
        acc = _cat(self.accuracy).double()
        num_groups = int(group.max()) + 1 if group.numel() else 0
        num_windows = int(index.max()) + 1 if index.numel() else 0
        shape = (num_groups, num_windows)
        count = torch.zeros(shape, dtype=torch.double).index_put_(
            (group, index), torch.ones_like(acc), accumulate=True
        )
        total = torch.zeros(shape, dtype=torch.double).index_put_(
            (group, index), acc, accumulate=True
        )
        sq = torch.zeros(shape, dtype=torch.double).index_put_(
            (group, index), acc * acc, accumulate=True
        )
        mean = total / count
        # Sample standard deviation across trajectories (Bessel-corrected).
        var = (sq - count * mean * mean) / (count - 1)
        std = torch.where(count > 1, var.clamp_min(0).sqrt(), torch.full_like(var, float("nan")))
        return {"mean": mean, "std": std, "count": count.long()}


def _cat(x) -> torch.Tensor:
    if isinstance(x, torch.Tensor):  # already concatenated by a DDP sync
        return x
    return torch.cat(x) if x else torch.zeros(0, dtype=torch.long)


def stop_precision_recall(confmat: torch.Tensor, stop: int = STOP) -> tuple[float, float]:
    """STOP precision and recall from a confusion matrix [true, pred]."""
    tp = confmat[stop, stop].double()
    predicted = confmat[:, stop].sum().double()
    actual = confmat[stop, :].sum().double()
    precision = (tp / predicted).item() if predicted > 0 else float("nan")
    recall = (tp / actual).item() if actual > 0 else float("nan")
    return precision, recall
