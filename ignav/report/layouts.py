"""Table layouts shared by the HTML report and the W&B panels: (columns, rows) of plain values.

Table 2 layout: one row per agent, Succ and SPL (%) per path type x difficulty, then overall Succ,
SPL, SoftSPL, Succ(NRNS). Table 3 layout: path types as rows, difficulties as columns, offline
accuracy (%). Taxonomy: episodes per outcome (success, each failure mode) per agent.
"""

from __future__ import annotations

import math

from ignav.eval.tables import DIFFICULTIES, PATH_TYPES
from ignav.report.runs import overall


def _pct(x):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(100 * x, 2)


def table2(summaries: dict[str, list[dict]], label: str = "Method") -> tuple[list, list]:
    """Table 2 layout of {agent: per-category rows}."""
    cols = [label]
    for p in PATH_TYPES:
        for d in DIFFICULTIES:
            cols += [f"{p.title()} {d.title()} Succ", f"{p.title()} {d.title()} SPL"]
    cols += ["Overall Succ", "Overall SPL", "Overall SoftSPL", "Overall Succ(NRNS)", "n"]
    data = []
    for agent, rows in summaries.items():
        cats = {(r.get("path_type"), r.get("difficulty")): r for r in rows}
        row = [agent]
        for p in PATH_TYPES:
            for d in DIFFICULTIES:
                r = cats.get((p, d)) or {}
                row += [_pct(r.get("success")), _pct(r.get("spl"))]
        o = overall(rows) or {}
        row += [_pct(o.get(m)) for m in ("success", "spl", "soft_spl", "nrns_success")]
        row.append(o.get("n"))
        data.append(row)
    return cols, data


def table3(offline: list[dict]) -> tuple[list, list]:
    """Table 3 layout of test_accuracy.csv rows (accuracy in %; `all` row and column)."""
    acc = {(r["path_type"], r["difficulty"]): float(r["accuracy"]) for r in offline}
    steps = {(r["path_type"], r["difficulty"]): int(r["steps"]) for r in offline}
    cols = ["path type", *DIFFICULTIES, "all"]
    data = []
    for p in (*PATH_TYPES, "all"):
        row = [p]
        for d in (*DIFFICULTIES, "all"):
            if (p, d) in acc:
                row.append(_pct(acc[(p, d)]))
                continue
            keys = [
                (pp, dd)
                for pp in PATH_TYPES
                for dd in DIFFICULTIES
                if (p in (pp, "all")) and (d in (dd, "all")) and (pp, dd) in acc
            ]
            n = sum(steps[k] for k in keys)
            row.append(_pct(sum(acc[k] * steps[k] for k in keys) / n) if n else None)
        data.append(row)
    return cols, data


def taxonomy(bars: list[tuple[str, dict[str, int]]]) -> tuple[list, list]:
    """Long form of the taxonomy bars: (agent, outcome, episodes)."""
    return ["agent", "outcome", "episodes"], [
        [label, outcome, int(n)] for label, counts in bars for outcome, n in counts.items()
    ]
