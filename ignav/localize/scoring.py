"""How a localiser's estimates are scored against the truth of held-out pairs (each measure once).

A pair is *in view by shared content* when the view sees at least `OVERLAP_SEEN` (25%) of the goal
image's horizon surfaces (`ignav.sim.visibility.goal_overlap`); the frustum label (the goal position
inside the field of view, unoccluded) is kept beside it for comparison. An estimate is *right* when
its bearing is within 10 degrees and its range within 25% of the truth. A pair without a fix counts
with the "straight ahead" answer (bearing 0), as a policy that ignores the localiser would.
"""

from __future__ import annotations

import numpy as np

from ignav.localize.base import GoalEstimate
from ignav.sim.visibility import OVERLAP_SEEN, overlap_seen

RIGHT_BEARING_DEG = 10.0
RIGHT_RANGE = 0.25
FACING_WALL_M = 0.75


def shares_nothing(overlap) -> np.ndarray:
    """bool: the pairs whose view shows none of the goal image's surfaces (overlap 0), the set the
    confidence threshold's false alarms are held on."""
    return np.asarray(overlap) <= 0.0


BANDS = (
    ("all", lambda t: np.ones(len(t["overlap"]), bool)),
    ("overlap 0", lambda t: shares_nothing(t["overlap"])),
    (f"overlap (0, {OVERLAP_SEEN:g})", lambda t: (t["overlap"] > 0) & ~overlap_seen(t["overlap"])),
    (f"overlap >= {OVERLAP_SEEN:g}", lambda t: overlap_seen(t["overlap"])),
    ("overlap >= 0.5", lambda t: t["overlap"] >= 0.5 - 1e-9),
    (f"goal faces a wall < {FACING_WALL_M:g} m", lambda t: t["facing_wall_m"] < FACING_WALL_M),
    ("blank goal image", lambda t: t["blank_goal"].astype(bool)),
)


def bearing_error_deg(estimate: GoalEstimate, truth: dict) -> np.ndarray:
    """Absolute bearing error in degrees, wrapped to [0, 180]."""
    d = np.asarray(estimate.bearing) - np.asarray(truth["bearing"])
    return np.degrees(np.abs(np.arctan2(np.sin(d), np.cos(d))))


def range_error(estimate: GoalEstimate, truth: dict) -> np.ndarray:
    """Relative range error |est - true| / true (NaN where there is no fix)."""
    return np.abs(np.asarray(estimate.range) - truth["range"]) / np.maximum(truth["range"], 1e-6)


def right(estimate: GoalEstimate, truth: dict) -> np.ndarray:
    """bool: bearing within 10 degrees and range within 25%."""
    with np.errstate(invalid="ignore"):
        return (bearing_error_deg(estimate, truth) <= RIGHT_BEARING_DEG) & (
            range_error(estimate, truth) <= RIGHT_RANGE
        )


def auc(score: np.ndarray, label: np.ndarray) -> float:
    """Area under the ROC curve of `score` for `label` (ties count half); NaN if a class is empty."""
    score = np.asarray(score, np.float64)
    label = np.asarray(label, bool)
    pos, neg = int(label.sum()), int((~label).sum())
    if pos == 0 or neg == 0:
        return float("nan")
    order = np.argsort(score, kind="stable")
    ranks = np.empty(len(score))
    sorted_scores = score[order]
    i = 0
    while i < len(score):
        j = i
        while j + 1 < len(score) and sorted_scores[j + 1] == sorted_scores[i]:
            j += 1
        ranks[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return float((ranks[label].sum() - pos * (pos + 1) / 2) / (pos * neg))


def f1(said: np.ndarray, seen: np.ndarray) -> float:
    """F1 of the detections `said` against `seen`."""
    said, seen = np.asarray(said, bool), np.asarray(seen, bool)
    hits = float((said & seen).sum())
    precision = hits / max(int(said.sum()), 1)
    recall = hits / max(int(seen.sum()), 1)
    return 2 * precision * recall / max(precision + recall, 1e-12)


def choose_in_view_threshold(estimate: GoalEstimate, truth: dict) -> float:
    """The in-view score threshold with the best F1 for shared content (choose it on val)."""
    seen = overlap_seen(truth["overlap"])
    grid = np.unique(np.concatenate([[0.0], np.asarray(estimate.in_view)]))
    scores = [f1(estimate.in_view > t, seen) for t in grid]
    return float(grid[int(np.argmax(scores))])


def false_alarms(estimate: GoalEstimate, truth: dict, confidence_threshold: float) -> dict:
    """Confident answers (confidence >= `confidence_threshold`) on pairs that do not share the goal
    view, as {set: (confident, pairs)} for two sets: `sharing_nothing` (overlap 0: the set
    `choose_confidence_threshold` holds to its limit) and `out_of_view` (sharing less than
    `OVERLAP_SEEN`: out of view by shared content, which includes the first)."""
    conf = np.asarray(estimate.confidence) >= confidence_threshold
    overlap = np.asarray(truth["overlap"])
    sets = {"sharing_nothing": shares_nothing(overlap), "out_of_view": ~overlap_seen(overlap)}
    return {k: (int((conf & m).sum()), int(m.sum())) for k, m in sets.items()}


def choose_confidence_threshold(
    estimate: GoalEstimate, truth: dict, precision: float = 0.95, false_alarm: float = 0.01
) -> float:
    """The smallest confidence threshold at which the confident answers on the pairs sharing the
    goal view are `precision` right and fire on at most `false_alarm` of the pairs sharing
    nothing (choose it on val); where none reaches both, the most precise one that fires at all."""
    conf = np.asarray(estimate.confidence)
    ok = right(estimate, truth)
    shared = overlap_seen(truth["overlap"])
    empty = shares_nothing(truth["overlap"])
    best, best_p = 1.0, -1.0
    for t in np.round(np.arange(0.01, 1.0, 0.01), 2):
        c = conf >= t
        if not (c & shared).any():
            break
        p = float(ok[c & shared].mean())
        fa = float(c[empty].mean()) if empty.any() else 0.0
        if p >= precision and fa <= false_alarm:
            return float(t)
        if p > best_p:
            best, best_p = float(t), p
    return best


def band_rows(
    estimate: GoalEstimate, truth: dict, in_view_threshold: float, confidence_threshold: float
) -> list[dict]:
    """One row per band of `BANDS`: counts, in-view AUC / F1, bearing, range, confident answers."""
    err = bearing_error_deg(estimate, truth)
    rerr = range_error(estimate, truth)
    ok = right(estimate, truth)
    fix = np.isfinite(np.asarray(estimate.range, np.float64))  # an estimate, however confident
    conf = np.asarray(estimate.confidence) >= confidence_threshold
    seen = overlap_seen(truth["overlap"])
    said = np.asarray(estimate.in_view) > in_view_threshold
    prior = np.degrees(np.abs(truth["bearing"]))
    rows = []
    for name, pick in BANDS:
        m = pick(truth)
        n = int(m.sum())
        row = {"band": name, "n": n}
        if n:
            row.update(
                in_view_auc=auc(estimate.in_view[m], seen[m]),
                in_view_auc_frustum=auc(estimate.in_view[m], truth["in_frustum"][m]),
                in_view_f1=f1(said[m], seen[m]) if seen[m].any() else float("nan"),
                fix=float(fix[m].mean()),
                bearing_mean=float(err[m].mean()),
                bearing_median=float(np.median(err[m])),
                bearing_within_10=float((err[m] <= RIGHT_BEARING_DEG).mean()),
                prior_bearing_median=float(np.median(prior[m])),
                range_median=float(np.median(rerr[m & fix])) if (m & fix).any() else float("nan"),
                confident=float(conf[m].mean()),
                confident_n=int((conf & m).sum()),
                confident_precision=float(ok[conf & m].mean())
                if (conf & m).any()
                else float("nan"),
            )
        rows.append(row)
    return rows


COLUMNS = (
    ("band", "band"),
    ("n", "n"),
    ("in_view_auc", "in-view AUC"),
    ("in_view_auc_frustum", "AUC (frustum label)"),
    ("in_view_f1", "in-view F1"),
    ("fix", "fix"),
    ("bearing_mean", "bearing mean (deg)"),
    ("bearing_median", "bearing median (deg)"),
    ("bearing_within_10", "within 10 deg"),
    ("prior_bearing_median", "straight-ahead median (deg)"),
    ("range_median", "range error median (fixes)"),
    ("confident", "confident"),
    ("confident_precision", "confident right"),
)


def _cell(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, int | np.integer):
        return str(int(value))
    if value is None or value != value:
        return "–"
    return f"{value:.3f}" if abs(value) < 1 else f"{value:.1f}"


def rows_markdown(rows: list[dict]) -> str:
    """The band rows as a Markdown table."""
    head = "| " + " | ".join(label for _, label in COLUMNS) + " |"
    rule = "|" + "---|" * len(COLUMNS)
    body = ["| " + " | ".join(_cell(r.get(k)) for k, _ in COLUMNS) + " |" for r in rows]
    return "\n".join([head, rule, *body])
