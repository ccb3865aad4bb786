"""Pretraining heads, their losses and held-out metrics.

Per-image encoders get the siamese `PairHead`: it sees two embeddings (observation o, goal g: the
encoder's recipe features, the very vectors the policy is later given) as [o, g, o*g, o-g].
Goal-fused encoders (one feature per (observation, goal) pair) get `FusedPairHead`, an MLP on that
one feature. Both predict the goal's position in the observation's frame (dx, dy), its bearing and
the heading difference (as unit vectors), the log geodesic distance, the STOP target (within the
success radius) and whether the goal is in view. For per-image encoders a contrastive term (InfoNCE
over the batch) pulls the embeddings of a place's twin view and goal view together, which is what
place retrieval measures; a goal-fused encoder has no per-image embedding, so it has neither.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

OUTPUTS = {"xy": 2, "bearing": 2, "dheading": 2, "geodesic": 1, "stop": 1, "visible": 1}
XY_SCALE = 4.0  # metres: dx, dy are regressed in these units
LOSS_WEIGHTS = {
    "xy": 1.0,
    "bearing": 2.0,
    "dheading": 0.5,
    "geodesic": 1.0,
    "stop": 1.0,
    "visible": 1.0,
    "retrieval": 0.5,
}
# Bearing pairs are weighted 0.25 out of view and 1.25 in view: where the goal is seen its bearing
# can be read off the image, elsewhere it is a guess from the layout.
BEARING_OUT_OF_VIEW = 0.25
TEMPERATURE = 0.1


def _mlp(width: int, hidden: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(width, hidden),
        nn.GELU(),
        nn.Linear(hidden, hidden),
        nn.GELU(),
        nn.Linear(hidden, sum(OUTPUTS.values())),
    )


def _named(y: torch.Tensor) -> dict[str, torch.Tensor]:
    """[B, sum(OUTPUTS)] -> the named outputs (1-wide ones squeezed to [B])."""
    out, i = {}, 0
    for name, n in OUTPUTS.items():
        out[name] = y[:, i : i + n].squeeze(-1) if n == 1 else y[:, i : i + n]
        i += n
    return out


class PairHead(nn.Module):
    """MLP over a pair of per-image embeddings -> the named outputs of OUTPUTS."""

    def __init__(self, dim: int, hidden: int = 256):
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.mlp = _mlp(4 * dim, hidden)

    def forward(self, obs: torch.Tensor, goal: torch.Tensor) -> dict[str, torch.Tensor]:
        o, g = self.norm(obs), self.norm(goal)
        return _named(self.mlp(torch.cat([o, g, o * g, o - g], dim=-1)))


class FusedPairHead(nn.Module):
    """MLP over one goal-fused feature (the encoder saw both images) -> the outputs of OUTPUTS."""

    def __init__(self, dim: int, hidden: int = 256):
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.mlp = _mlp(dim, hidden)

    def forward(self, fused: torch.Tensor) -> dict[str, torch.Tensor]:
        return _named(self.mlp(self.norm(fused)))


def _unit(angle: torch.Tensor) -> torch.Tensor:
    return torch.stack([torch.cos(angle), torch.sin(angle)], dim=-1)


def _angle_loss(pred: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """1 - cos(predicted angle - true angle), per pair (pred is an unnormalised 2-vector)."""
    return 1.0 - (F.normalize(pred, dim=-1) * _unit(angle)).sum(-1)


def retrieval_loss(query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
    """Symmetric InfoNCE: row i of `query` matches row i of `key`, the other rows are negatives."""
    if len(query) < 2:
        return query.new_zeros(())
    q, k = F.normalize(query, dim=-1), F.normalize(key, dim=-1)
    logits = q @ k.T / TEMPERATURE
    labels = torch.arange(len(q), device=q.device)
    return 0.5 * (F.cross_entropy(logits, labels) + F.cross_entropy(logits.T, labels))


def pair_losses(
    out: dict[str, torch.Tensor], t: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """Per-target losses (means over the batch) for the head's outputs and the pair targets."""
    xy = torch.stack([t["dx"], t["dy"]], -1) / XY_SCALE
    w = BEARING_OUT_OF_VIEW + t["visible"]
    return {
        "xy": F.smooth_l1_loss(out["xy"], xy),
        "bearing": (w * _angle_loss(out["bearing"], t["bearing"])).sum() / w.sum(),
        "dheading": _angle_loss(out["dheading"], t["dheading"]).mean(),
        "geodesic": F.smooth_l1_loss(out["geodesic"], torch.log1p(t["geodesic"])),
        "stop": F.binary_cross_entropy_with_logits(out["stop"], t["stop"]),
        "visible": F.binary_cross_entropy_with_logits(out["visible"], t["visible"]),
    }


def total_loss(losses: dict[str, torch.Tensor]) -> torch.Tensor:
    """Weighted sum of the named losses (LOSS_WEIGHTS)."""
    return sum(LOSS_WEIGHTS[k] * v for k, v in losses.items())


def f1(pred: np.ndarray, true: np.ndarray) -> tuple[float, float, float]:
    """(precision, recall, F1) of boolean predictions; 0 where undefined."""
    tp = float((pred & true).sum())
    precision = tp / max(float(pred.sum()), 1.0)
    recall = tp / max(float(true.sum()), 1.0)
    return precision, recall, 2 * precision * recall / max(precision + recall, 1e-12)


def angle_error_deg(pred: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """|predicted - true| in degrees, in [0, 180]; pred [N, 2] unit-ish vectors, angle [N]."""
    d = np.arctan2(pred[:, 1], pred[:, 0]) - angle
    return np.abs(np.degrees(np.arctan2(np.sin(d), np.cos(d))))


def pair_metrics(out: dict[str, np.ndarray], t: dict[str, np.ndarray]) -> dict[str, float]:
    """Held-out figures over pairs: bearing errors (all, goal in view), STOP and visibility F1."""
    vis = t["visible"] > 0.5
    bear = angle_error_deg(out["bearing"], t["bearing"])
    stop_p, stop_r, stop_f1 = f1(out["stop"] > 0, t["stop"] > 0.5)
    _, _, vis_f1 = f1(out["visible"] > 0, vis)
    geo = np.abs(np.expm1(out["geodesic"]) - t["geodesic"])
    # Which side the goal is on (the turn towards it): predicted bearing's sign against the truth's.
    side = np.sign(np.arctan2(out["bearing"][:, 1], out["bearing"][:, 0])) == np.sign(t["bearing"])
    return {
        "pairs": float(len(bear)),
        "visible_pairs": float(vis.sum()),
        "bearing_err_deg": float(np.mean(bear)),
        "bearing_err_visible_deg": float(np.mean(bear[vis])) if vis.any() else math.nan,
        "bearing_err_visible_median_deg": float(np.median(bear[vis])) if vis.any() else math.nan,
        # The error of always answering "straight ahead" on the same pairs: the bar to clear.
        "bearing_err_visible_ahead_deg": (
            float(np.mean(np.abs(np.degrees(t["bearing"][vis])))) if vis.any() else math.nan
        ),
        "bearing_side_acc_visible": float(np.mean(side[vis])) if vis.any() else math.nan,
        "dheading_err_deg": float(np.mean(angle_error_deg(out["dheading"], t["dheading"]))),
        "geodesic_median_err_m": float(np.median(geo)),
        "stop_precision": stop_p,
        "stop_recall": stop_r,
        "stop_f1": stop_f1,
        "visible_f1": vis_f1,
    }


def retrieval_top1(query: np.ndarray, gallery: np.ndarray, truth: np.ndarray) -> float:
    """Share of queries whose nearest gallery row (cosine) is gallery[truth[i]]."""
    q = query / np.maximum(np.linalg.norm(query, axis=1, keepdims=True), 1e-12)
    g = gallery / np.maximum(np.linalg.norm(gallery, axis=1, keepdims=True), 1e-12)
    return float(np.mean(np.argmax(q @ g.T, axis=1) == truth))
