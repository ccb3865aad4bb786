"""How far can `localizer=geometric`'s search go? Its proposals' ceiling, and a learned reranker.

    python experiments/localize/ceiling.py            # writes experiments/localize/ceiling.{md,csv}

For the pairs of three sets (val: 288; the in-view weights' 2,880 train-scene pairs, scenes 0-39;
2,160 more train-scene pairs, scenes 40-69), on the pairs sharing >= 25% of the goal view (the
proposals of the analyses the localiser fits: near-wall ones where it takes that path,
`GeometricLocalizer.fitted_analyses`):
- by the goal image's columns with a depth (0: a wall nearer than about 1.3 m fills its top row),
  the share the localiser gets within 10 deg, the share where its best-scored proposal is within
  10 deg before refinement, and where *any* proposal is (the most a better choice could give);
- a reranker, fitted on the first train-scene set (free labels: a proposal is right when its goal
  lies within 10 deg and 25% of range of the truth) over each proposal's verification statistics,
  and scored on the other two: does a learned choice beat the hand-made score?
- a learned confidence: a logistic P(right) over the in-view features, fitted on the same
  train-scene pairs, its threshold chosen on val as `ignav.analysis.localize` chooses it (>= 95%
  right, <= 1% false alarms): how much does it cover where the shipped confidence covers little?

Public names only; deterministic (torch seeded, one thread). About 2 minutes on one core.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from ignav.localize import build_localizer
from ignav.localize.geometric import STATS, estimate_from_stats, fit_in_view_weights, fit_proposals
from ignav.localize.pairs import build_pairs
from ignav.localize.scoring import (
    bearing_error_deg,
    choose_confidence_threshold,
    right,
    shares_nothing,
)
from ignav.sim.visibility import overlap_seen
from ignav.utils.run_dirs import compose_app_config

HERE = Path(__file__).resolve().parent
SETS = {  # name: (split, overrides, views per goal)
    "val": ("val", [], 6),
    "train scenes 0-39": (
        "train",
        ["data.scenes.train.count=40", "data.episodes_per_category.train=4"],
        3,
    ),
    "train scenes 40-69": (
        "train",
        [
            "data.scenes.train.seed_start=40",
            "data.scenes.train.count=30",
            "data.episodes_per_category.train=4",
        ],
        3,
    ),
}
BANDS = ((0, 1), (1, 30), (30, 60), (60, 129))  # goal columns with a depth
TEN = math.radians(10.0)


def angle(a):
    return np.abs(np.angle(np.exp(1j * a)))


def search(loc, pairs):
    """Per pair: the localiser's answer, and every proposal's motion and verification."""
    stats = loc.statistics(pairs.goal_rgb, pairs.rgb)
    props = []
    for b in range(len(pairs)):
        g, v = loc.analyse(pairs.goal_rgb[b]), loc.analyse(pairs.rgb[b])
        hyps, rows = fit_proposals(*loc.fitted_analyses(g, v), loc.camera, loc.config)
        rows[:, STATS.index("goal_columns")] = np.isfinite(g[0]).sum()  # the image's own count
        props.append((hyps, rows))
    return stats, props


def features(st):
    """Per proposal: its verification as shares of the 128 columns, plus range and turn."""
    c = {n: st[:, i] for i, n in enumerate(STATS)}
    return np.stack([c["inliers"] / 128, c["contradictions"] / 128, c["in_view_columns"] / 128,
                     c["rare_inliers"] / 128, c["score"] / 128, c["floor"] / 128,
                     c["inliers"] / np.maximum(c["in_view_columns"], 1), c["range"] / 5,
                     np.abs(c["heading"]), np.abs(c["bearing"]),
                     np.log1p(c["inliers"])], 1)  # fmt: skip


def proposal_right(pairs, b, hyps):
    tb, tr = pairs.truth["bearing"][b], pairs.truth["range"][b]
    bearing, rng = np.arctan2(hyps[:, 2], hyps[:, 1]), np.hypot(hyps[:, 1], hyps[:, 2])
    return angle(bearing - tb) <= TEN, (angle(bearing - tb) <= TEN) & (
        np.abs(rng - tr) <= 0.25 * tr
    )


def fit_reranker(groups, hidden, steps=400, seed=0):
    """A listwise softmax over each pair's proposals (the right ones' share of the probability)."""
    torch.manual_seed(seed)
    x = torch.tensor(np.concatenate([f for f, _ in groups]), dtype=torch.float32)
    y = torch.tensor(np.concatenate([r for _, r in groups]), dtype=torch.float32)
    seg = torch.tensor(np.repeat(np.arange(len(groups)), [len(f) for f, _ in groups]))
    mu, sd = x.mean(0), x.std(0) + 1e-6
    layers = [torch.nn.Linear(x.shape[1], hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, 1)]
    net = torch.nn.Sequential(*layers) if hidden else torch.nn.Linear(x.shape[1], 1)
    opt = torch.optim.Adam(net.parameters(), lr=0.01, weight_decay=1e-3)
    for _ in range(steps):
        z = net((x - mu) / sd).squeeze(1)
        m = torch.zeros(len(groups)).index_reduce_(
            0, seg, z.detach(), "amax", include_self=False
        )  # beta API
        e = torch.exp(z - m[seg])
        den = torch.zeros(len(groups)).index_add(0, seg, e)
        num = torch.zeros(len(groups)).index_add(0, seg, e * y)
        loss = -(torch.log(num + 1e-12) - torch.log(den)).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return lambda f: (
        net((torch.tensor(f, dtype=torch.float32) - mu) / sd).squeeze(1).detach().numpy()
    )


def main() -> None:
    torch.set_num_threads(1)
    loc = build_localizer("geometric")
    score_col = STATS.index("score")
    rows, data = [], {}
    for name, (split, overrides, views) in SETS.items():
        pairs = build_pairs(
            compose_app_config("localize", ["progress=false", *overrides]), split, views
        )
        stats, props = search(loc, pairs)
        share = overlap_seen(pairs.truth["overlap"])
        # the localiser's answer (no fix: straight ahead), as the app scores it
        answer_ok = bearing_error_deg(loc.scores(stats), pairs.truth) <= 10.0
        n_goal = stats[:, STATS.index("goal_columns")]
        top_ok, any_ok = np.zeros(len(pairs), bool), np.zeros(len(pairs), bool)
        groups = []
        for b, (hyps, st) in enumerate(props):
            if len(hyps) == 0:
                top_ok[b] = any_ok[b] = angle(pairs.truth["bearing"][b]) <= TEN  # straight ahead
                continue
            ok10, ok_both = proposal_right(pairs, b, hyps)
            top_ok[b] = ok10[np.argmax(st[:, score_col])]
            any_ok[b] = ok10.any()
            if share[b] and ok_both.any():
                groups.append((features(st), ok_both.astype(np.float32)))
        data[name] = (pairs, props, share, groups, stats)
        for lo, hi in ((0, 129), *BANDS):
            m = share & (n_goal >= lo) & (n_goal < hi)
            rows.append({"pairs": name, "goal columns with a depth": "all" if hi == 129 and lo == 0
                         else f"[{lo}, {hi})", "n": int(m.sum()),
                         "localiser within 10 deg": round(float(answer_ok[m].mean()), 3) if m.any() else "",
                         "best-scored proposal within 10 deg": round(float(top_ok[m].mean()), 3) if m.any() else "",
                         "any proposal within 10 deg": round(float(any_ok[m].mean()), 3) if m.any() else ""})  # fmt: skip
    # the reranker: fitted on the first train-scene set, scored on val and the second
    fit_on = data["train scenes 0-39"][3]
    rerank_rows = []
    for hidden in (0, 32):
        rank = fit_reranker(fit_on, hidden)
        for name in ("train scenes 0-39", "val", "train scenes 40-69"):
            pairs, props, share, _, _ = data[name]
            got_score, got_rank, n = 0, 0, 0
            for b, (hyps, st) in enumerate(props):
                if not share[b] or len(hyps) == 0:
                    continue
                ok10, _ = proposal_right(pairs, b, hyps)
                got_score += ok10[np.argmax(st[:, score_col])]
                got_rank += ok10[np.argmax(rank(features(st)))]
                n += 1
            rerank_rows.append({"reranker": "linear" if not hidden else f"MLP ({hidden} hidden)",
                                "pairs": name, "n (sharing, with proposals)": n,
                                "score's choice within 10 deg": round(got_score / n, 3),
                                "reranker's choice within 10 deg": round(got_rank / n, 3)})  # fmt: skip
    # a learned confidence against the shipped one, each with its threshold chosen on val
    conf_rows = []
    pairs, _, _, _, stats = data["train scenes 0-39"]
    ok = right(loc.scores(stats), pairs.truth)
    weights = fit_in_view_weights(stats, ok, loc.camera.width, loc.config.floor_weight)

    def learned(st):
        est = estimate_from_stats(st, replace(loc.config, in_view_weights=weights), 128)
        return replace(
            est, confidence=np.where(st[:, 0] >= loc.config.min_inliers, est.in_view, 0.0)
        )

    for kind, score in (("shipped", loc.scores), ("logistic P(right)", learned)):
        t = choose_confidence_threshold(score(data["val"][4]), data["val"][0].truth)
        for name in ("val", "train scenes 40-69"):
            pairs, _, _, _, st = data[name]
            est = score(st)
            c, ok = est.confidence >= t, right(est, pairs.truth)
            shared, empty = (
                overlap_seen(pairs.truth["overlap"]),
                shares_nothing(pairs.truth["overlap"]),
            )
            conf_rows.append({"confidence": kind, "threshold (val)": round(t, 2), "pairs": name,
                              "coverage (sharing)": round(float(c[shared].mean()), 3),
                              "right": round(float(ok[c & shared].mean()), 3) if (c & shared).any() else "",
                              "false alarms": f"{c[empty].mean():.3f} ({c[empty].sum()}/{empty.sum()})"})  # fmt: skip
    md = ["# The geometric localiser's search: its ceiling, and a learned reranker", "",
          "Pairs sharing >= 25% of the goal view. No proposal counts as straight ahead. "
          "Proposals before refinement. `python experiments/localize/ceiling.py`.", ""]  # fmt: skip
    for table in (rows, rerank_rows, conf_rows):
        keys = list(table[0])
        md += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        md += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in table] + [""]
    (HERE / "ceiling.md").write_text("\n".join(md))
    with (HERE / "ceiling.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\n".join(md))


if __name__ == "__main__":
    main()
