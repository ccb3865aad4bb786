"""Metrics as torchmetrics: offline action accuracy (per split, per window index) and online Success/SPL.

Imports only torch and torchmetrics, so `models/` may use it.
"""

from __future__ import annotations

import torch
from torchmetrics import Metric

# ---------------------------------------------------------------------------------------------------
# offline (issue 4): action accuracy overall, per path type x difficulty, per window index
# ---------------------------------------------------------------------------------------------------
# A "group" is one path type x difficulty cell, coded path_type * num_difficulties + difficulty by the
# caller (this module may not import the simulator's names). Padded steps carry mask=False and count
# nowhere. States are sums or concatenations, so they reduce correctly across DDP processes.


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


def stop_precision_recall(confmat: torch.Tensor, stop: int = 0) -> tuple[float, float]:
    """STOP precision and recall from a confusion matrix [true, pred]."""
    tp = confmat[stop, stop].double()
    predicted = confmat[:, stop].sum().double()
    actual = confmat[stop, :].sum().double()
    precision = (tp / predicted).item() if predicted > 0 else float("nan")
    recall = (tp / actual).item() if actual > 0 else float("nan")
    return precision, recall


# ---------------------------------------------------------------------------------------------------
# online (issue 5): Success, SPL, SoftSPL aggregated over rollout episodes
# ---------------------------------------------------------------------------------------------------
# Per-episode definitions follow DESIGN.md (habitat-lab's measures); they are re-stated here in torch
# because this module may not import the simulator. Aggregation is over episodes, with percentile
# bootstrap confidence intervals computed from a seeded generator so a table is reproducible.


# Per-episode values that an online evaluation reports (means over episodes); order = table order.
ONLINE_METRICS = (
    "success",
    "spl",
    "soft_spl",
    "nrns_success",
    "distance_to_goal",
    "collisions",
    "episode_length",
)


def _t(x) -> torch.Tensor:
    return torch.as_tensor(x, dtype=torch.float64)


def success(called_stop, distance_to_goal, success_distance: float = 1.0) -> torch.Tensor:
    """Habitat success: 1 where STOP was called with geodesic distance to the goal < success_distance."""
    return (
        torch.as_tensor(called_stop, dtype=torch.bool) & (_t(distance_to_goal) < success_distance)
    ).double()


def spl(success_, geodesic, path_length) -> torch.Tensor:
    """Success weighted by path length: S * l / max(l, p)."""
    geo, p = _t(geodesic), _t(path_length)
    return _t(success_) * geo / torch.maximum(geo, p).clamp_min(1e-12)


def soft_spl(distance_to_goal, geodesic, path_length) -> torch.Tensor:
    """SoftSPL: max(0, 1 - d_T / l) * l / max(l, p); needs no STOP."""
    d, geo, p = _t(distance_to_goal), _t(geodesic), _t(path_length)
    progress = (1.0 - d / geo.clamp_min(1e-12)).clamp_min(0.0)
    return progress * geo / torch.maximum(geo, p).clamp_min(1e-12)


def nrns_success(final_euclidean, radius: float = 1.0) -> torch.Tensor:
    """NRNS convention: euclidean distance to the goal <= radius at the end, STOP not required."""
    return (_t(final_euclidean) <= radius).double()


def bootstrap_ci(
    values, num_resamples: int = 1000, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean of `values` (nan for no values)."""
    v = _t(values).flatten()
    if v.numel() == 0:
        return float("nan"), float("nan")
    gen = torch.Generator().manual_seed(seed)
    idx = torch.randint(0, v.numel(), (num_resamples, v.numel()), generator=gen)
    means = v[idx].mean(dim=1)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = torch.quantile(means, torch.tensor([alpha, 1.0 - alpha], dtype=torch.float64))
    return float(lo), float(hi)


class BootstrapMean(Metric):
    """Mean of per-episode values with a bootstrap confidence interval and the episode count."""

    full_state_update = False

    def __init__(self, num_resamples: int = 1000, confidence: float = 0.95, seed: int = 0, **kw):
        super().__init__(**kw)
        self.num_resamples, self.confidence, self.seed = num_resamples, confidence, seed
        self.add_state("values", default=[], dist_reduce_fx="cat")

    def update(self, values) -> None:
        """Add per-episode values."""
        self.values.append(_t(values).flatten().to(self.device))

    def compute(self) -> dict[str, float]:
        """Return mean, ci_low, ci_high and n."""
        v = _cat(self.values)
        lo, hi = bootstrap_ci(v.cpu(), self.num_resamples, self.confidence, self.seed)
        mean = float(v.mean()) if v.numel() else float("nan")
        return {"mean": mean, "ci_low": lo, "ci_high": hi, "n": int(v.numel())}


class OnlineNavMetrics(Metric):
    """Success, SPL, SoftSPL, NRNS success, final distance, collisions and length over episodes."""

    full_state_update = False

    def __init__(self, success_distance: float = 1.0, nrns_radius: float = 1.0, **kw):
        super().__init__(**kw)
        self.success_distance, self.nrns_radius = success_distance, nrns_radius
        for name in ONLINE_METRICS:
            self.add_state(name, default=[], dist_reduce_fx="cat")

    def update(
        self,
        called_stop,
        distance_to_goal,
        final_euclidean,
        geodesic,
        path_length,
        collisions,
        episode_length,
    ) -> None:
        """Add a batch of finished episodes from their primitive measurements."""
        s = success(called_stop, distance_to_goal, self.success_distance)
        values = {
            "success": s,
            "spl": spl(s, geodesic, path_length),
            "soft_spl": soft_spl(distance_to_goal, geodesic, path_length),
            "nrns_success": nrns_success(final_euclidean, self.nrns_radius),
            "distance_to_goal": _t(distance_to_goal),
            "collisions": _t(collisions),
            "episode_length": _t(episode_length),
        }
        for name, v in values.items():
            getattr(self, name).append(v.flatten().to(self.device))

    def compute(self) -> dict[str, float]:
        """Return the mean of every metric (nan before any episode)."""
        out = {}
        for name in ONLINE_METRICS:
            v = _cat(getattr(self, name))
            out[name] = float(v.mean()) if v.numel() else float("nan")
        return out


def _cat(state) -> torch.Tensor:
    # After a distributed sync a list state is already one tensor.
    if isinstance(state, torch.Tensor):
        return state.double()
    return torch.cat(state).double() if state else torch.zeros(0, dtype=torch.float64)


# Failure taxonomy for unsuccessful episodes. Action ids are the contract's (ignav.sim.agent), spelled
# out because this module may not import the simulator.
FAILURE_MODES = ("early_stop", "timeout", "stuck", "oscillation")
_STOP, _FORWARD, _LEFT, _RIGHT = 0, 1, 2, 3


def classify_failure(
    succeeded: bool,
    called_stop: bool,
    actions,
    collided,
    window: int = 20,
    stuck_fraction: float = 0.5,
    oscillation_fraction: float = 0.5,
) -> str | None:
    """Name why an episode failed: early_stop, stuck, oscillation or timeout (None on success).

    A STOP that did not succeed is an early stop. An episode that ran to its step limit is `stuck`
    when at least `stuck_fraction` of its last `window` steps collided, `oscillation` when at least
    `oscillation_fraction` of the turns among its last `window` actions reverse the previous turn
    (left after right or right after left, forward moves in between ignored), otherwise `timeout`.
    """
    if succeeded:
        return None
    if called_stop:
        return "early_stop"
    acts = [int(a) for a in actions][-window:]
    hits = [bool(c) for c in collided][-window:]
    if hits and sum(hits) >= stuck_fraction * len(hits):
        return "stuck"
    turns = [a for a in acts if a in (_LEFT, _RIGHT)]
    reversals = sum(turns[i] != turns[i - 1] for i in range(1, len(turns)))
    if len(turns) >= 4 and reversals >= oscillation_fraction * (len(turns) - 1):
        return "oscillation"
    return "timeout"
