"""Result tables of online evaluation: per category summaries, paper-style Markdown, CSV, JSON lines.

The main table is laid out like the paper's Table 2: one row per agent, column groups Straight and
Curved x Easy/Medium/Hard with Succ and SPL (in %), plus the overall figures. A detailed table gives
every metric with its bootstrap 95% CI, the episode count and the failure taxonomy per category
(ignav.eval.metrics.FAILURE_MODES: premature stops per distance band, missed stops, stuck,
oscillation, timeout). `SweepTable` is a Hydra callback that gathers the `summary.json` of every job
of a multirun (e.g. `eval.sampling.k=1,2,3,4` or `eval.stop=sample,argmax`) into one sweep table in
the sweep directory, with the premature- and missed-stop rates of each job; when the jobs sweep one
number (e.g. `-m eval.stop=head eval.stop_head.tau=0.5,1,1.5`) it also draws those rates and
Success against it (`sweep_stops.png`). Results are also split
by goal view: blank (mostly one flat surface, ignav.sim.views) or textured.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback as HydraCallback

from ignav.eval.metrics import FAILURE_MODES, ONLINE_METRICS, PREMATURE_STOP_MODES, bootstrap_ci
from ignav.io import atomic_file
from ignav.task import DIFFICULTIES, PATH_TYPES

OVERALL = "overall"
GOAL_VIEW = "goal_view"  # the path-type column of the rows split by blank / textured goal views
# Metrics shown as percentages (rates); the others are shown in their own units.
PERCENT = {"success", "spl", "soft_spl", "nrns_success"}
HEADERS = {
    "success": "Succ",
    "spl": "SPL",
    "soft_spl": "SoftSPL",
    "nrns_success": "Succ(NRNS)",
    "distance_to_goal": "dist (m)",
    "collisions": "coll/ep",
    "wall_collisions": "wall coll/ep",
    "furniture_collisions": "furniture coll/ep",
    "episode_length": "steps",
}


def _has(r, key) -> bool:
    return key in r if isinstance(r, Mapping) else hasattr(r, key)


def _get(r, key):
    return r[key] if isinstance(r, Mapping) else getattr(r, key)


def summarize(results: Sequence, num_resamples: int = 1000, seed: int = 0) -> list[dict[str, Any]]:
    """Rows per (path type, difficulty) present, per goal view (blank / textured, where results say),
    then `overall`: means, 95% CIs, n, failure counts."""
    groups: dict[tuple[str, str], list] = {}
    for r in results:
        groups.setdefault((_get(r, "path_type"), _get(r, "difficulty")), []).append(r)
    order = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES if (p, d) in groups]
    order += sorted(k for k in groups if k not in order)  # unknown categories still get a row
    rows = [_row(p, d, groups[(p, d)], num_resamples, seed) for p, d in order]
    # Results that carry the blank-goal flag are also split by it (rows "goal_view" x blank/textured).
    flagged = [r for r in results if _has(r, "blank_goal")]
    for name, value in (("blank", True), ("textured", False)):
        sub = [r for r in flagged if bool(_get(r, "blank_goal")) == value]
        if sub:
            rows.append(_row(GOAL_VIEW, name, sub, num_resamples, seed))
    rows.append(_row(OVERALL, OVERALL, list(results), num_resamples, seed))
    return rows


def _row(path_type, difficulty, rs, num_resamples, seed) -> dict[str, Any]:
    row: dict[str, Any] = {"path_type": path_type, "difficulty": difficulty, "n": len(rs)}
    for m in ONLINE_METRICS:
        values = [float(_get(r, m)) for r in rs]
        row[m] = sum(values) / len(values) if values else math.nan
        row[f"{m}_ci_low"], row[f"{m}_ci_high"] = bootstrap_ci(values, num_resamples, seed=seed)
    failures = [_get(r, "failure") for r in rs]
    for mode in FAILURE_MODES:
        row[f"fail_{mode}"] = sum(f == mode for f in failures)
    return row


def _find(rows, path_type, difficulty):
    return next(
        (r for r in rows if r["path_type"] == path_type and r["difficulty"] == difficulty), None
    )


def _pct(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def table2_markdown(summaries: Mapping[str, list[dict]]) -> str:
    """Paper Table 2 layout: agent rows; Straight/Curved x Easy/Medium/Hard Succ and SPL (%), overall."""
    head = ["Method"]
    sub = [""]
    for p in PATH_TYPES:
        for d in DIFFICULTIES:
            head += [f"{p.title()} {d.title()}", ""]
            sub += ["Succ", "SPL"]
    head += ["Overall", "", "", ""]
    sub += ["Succ", "SPL", "SoftSPL", "Succ(NRNS)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines.append("| " + " | ".join(sub) + " |")
    for label, rows in summaries.items():
        cells = [label]
        for p in PATH_TYPES:
            for d in DIFFICULTIES:
                r = _find(rows, p, d)
                cells += [_pct(r and r["success"]), _pct(r and r["spl"])]
        o = _find(rows, OVERALL, OVERALL)
        cells += [_pct(o[m]) for m in ("success", "spl", "soft_spl", "nrns_success")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _with_ci(row, m) -> str:
    if row["n"] == 0:
        return "–"
    scale, fmt = (100.0, "{:.1f}") if m in PERCENT else (1.0, "{:.2f}")
    mean, lo, hi = (row[m] * scale, row[f"{m}_ci_low"] * scale, row[f"{m}_ci_high"] * scale)
    return f"{fmt.format(mean)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def detail_markdown(label: str, rows: list[dict]) -> str:
    """Every metric with its 95% CI, n and failure counts per category, for one agent."""
    head = ["path type", "difficulty", "n"] + [HEADERS[m] for m in ONLINE_METRICS]
    head += [f"fail: {m}" for m in FAILURE_MODES]
    lines = [f"**{label}** (mean [95% bootstrap CI]; rates in %)", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["path_type"], r["difficulty"], str(r["n"])]
        cells += [_with_ci(r, m) for m in ONLINE_METRICS]
        cells += [str(r[f"fail_{m}"]) for m in FAILURE_MODES]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def full_markdown(
    summaries: Mapping[str, list[dict]], title: str = "Online evaluation", notes=()
) -> str:
    """The Table 2 layout followed by one detailed table per agent; `notes`: lines under the
    title (what the rows' inputs were, e.g. camera only at test)."""
    parts = [f"# {title}", "", *[f"> {n}" for n in notes], *([""] if notes else [])]
    parts += [table2_markdown(summaries), ""]
    for label, rows in summaries.items():
        parts += [detail_markdown(label, rows), ""]
    return "\n".join(parts)


def csv_columns() -> list[str]:
    """Columns of the results CSV (one row per agent x category)."""
    cols = ["agent", "path_type", "difficulty", "n"]
    for m in ONLINE_METRICS:
        cols += [m, f"{m}_ci_low", f"{m}_ci_high"]
    return cols + [f"fail_{m}" for m in FAILURE_MODES]


def write_csv(path, summaries: Mapping[str, list[dict]]) -> Path:
    """Write one CSV row per agent and category."""
    with atomic_file(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=csv_columns())
        w.writeheader()
        for label, rows in summaries.items():
            for r in rows:
                w.writerow({"agent": label, **{k: r[k] for k in csv_columns()[1:]}})
    return Path(path)


def write_jsonl(path, records: Iterable[dict]) -> Path:
    """Write one JSON object per line (per-episode records)."""
    with atomic_file(path) as tmp, open(tmp, "w") as f:
        for rec in records:
            f.write(json.dumps(rec) + "\n")
    return Path(path)


def read_jsonl(path) -> list[dict]:
    """Read the records written by `write_jsonl`."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def write_results(
    out_dir,
    summaries: Mapping[str, list[dict]],
    episodes: Iterable[dict],
    extra: dict | None = None,
) -> dict[str, Path]:
    """Write results.md, results.csv, episodes.jsonl and summary.json into `out_dir`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "results.md"
    with atomic_file(md) as tmp:
        tmp.write_text(full_markdown(summaries, notes=(extra or {}).get("notes") or ()) + "\n")
    summary = out / "summary.json"
    with atomic_file(summary) as tmp:
        tmp.write_text(json.dumps({"agents": summaries, **(extra or {})}, indent=1, default=str))
    return {
        "markdown": md,
        "csv": write_csv(out / "results.csv", summaries),
        "episodes": write_jsonl(out / "episodes.jsonl", episodes),
        "summary": summary,
    }


# ------------------------------------------------------------------------------------------------
# Multirun sweeps (e.g. `python -m ignav.evaluate -m eval.sampling.k=1,2,3,4`)
# ------------------------------------------------------------------------------------------------


def sweep_rows(sweep_dir) -> list[dict[str, Any]]:
    """One row per (job, agent) from the `summary.json` files under a multirun directory."""
    rows = []
    files = sorted(Path(sweep_dir).glob("*/summary.json"), key=lambda p: _job_order(p.parent.name))
    datas = [json.loads(f.read_text()) for f in files]
    # Label a job by what it sweeps: the overrides that are not shared by every job.
    common = set.intersection(*(set(d.get("overrides", [])) for d in datas)) if datas else set()
    for f, data in zip(files, datas):
        job = " ".join(o for o in data.get("overrides", []) if o not in common) or f.parent.name
        for label, cats in data["agents"].items():
            o = _find(cats, OVERALL, OVERALL)
            row = {"job": job, "agent": label, "n": o["n"]}
            row.update({m: o[m] for m in ONLINE_METRICS})
            row.update({f"{m}_ci_low": o[f"{m}_ci_low"] for m in ("success", "spl")})
            row.update({f"{m}_ci_high": o[f"{m}_ci_high"] for m in ("success", "spl")})
            n_all = max(o["n"], 1)
            row["premature_stop"] = sum(o.get(f"fail_{m}", 0) for m in PREMATURE_STOP_MODES) / n_all
            row["missed_stop"] = o.get("fail_missed_stop", 0) / n_all
            for d in DIFFICULTIES:
                sub = [c for c in cats if c["difficulty"] == d]
                n = sum(c["n"] for c in sub)
                row[f"success_{d}"] = sum(c["success"] * c["n"] for c in sub) / n if n else math.nan
            rows.append(row)
    return rows


def _job_order(name: str):
    return (0, int(name)) if name.isdigit() else (1, name)


def sweep_markdown(rows: list[dict]) -> str:
    """One row per job and agent: overall metrics with CIs, Succ per difficulty, stop failure rates (%)."""
    head = ["job", "agent", "n", "Succ", "SPL", "SoftSPL", "Succ(NRNS)"]
    head += [f"Succ {d}" for d in DIFFICULTIES] + ["premature stop", "missed stop"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ci = {
            m: f"{_pct(r[m])} [{_pct(r[f'{m}_ci_low'])}, {_pct(r[f'{m}_ci_high'])}]"
            for m in ("success", "spl")
        }
        cells = [r["job"], r["agent"], str(r["n"]), ci["success"], ci["spl"]]
        cells += [_pct(r["soft_spl"]), _pct(r["nrns_success"])]
        cells += [_pct(r[f"success_{d}"]) for d in DIFFICULTIES]
        cells += [_pct(r["premature_stop"]), _pct(r["missed_stop"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_sweep(sweep_dir) -> Path | None:
    """Write sweep.md and sweep.csv into a multirun directory; None when no job left a summary."""
    rows = sweep_rows(sweep_dir)
    if not rows:
        return None
    out = Path(sweep_dir)
    with atomic_file(out / "sweep.md") as tmp:
        tmp.write_text("# Online evaluation sweep\n\n" + sweep_markdown(rows) + "\n")
    with atomic_file(out / "sweep.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    swept = swept_number(rows)
    if swept is not None:
        from ignav.eval.pictures import plot_stop_sweep  # deferred: matplotlib

        with atomic_file(out / "sweep_stops.png") as tmp:
            plot_stop_sweep(tmp, rows, *swept)
    return out / "sweep.md"


def swept_number(rows: list[dict]) -> tuple[str, list[float], list[str]] | None:
    """(key, value per row, group per row) when the jobs sweep a numeric setting.

    Every job must name the same settings; the x axis is the numeric one with the most distinct
    values (e.g. eval.stop_head.tau), and the other swept settings label each row's group (e.g.
    "eval.stop_head.n=2"; "" when there are none). None when no setting is a number that varies.
    """
    jobs = [dict(o.partition("=")[::2] for o in r["job"].split()) for r in rows]
    if not jobs or any(set(j) != set(jobs[0]) for j in jobs) or any("" in j.values() for j in jobs):
        return None

    def number(v):
        try:
            return float(v)
        except ValueError:
            return None

    numeric = [
        k
        for k in jobs[0]
        if all(number(j[k]) is not None for j in jobs) and len({j[k] for j in jobs}) > 1
    ]
    if not numeric:
        return None
    key = max(numeric, key=lambda k: len({j[k] for j in jobs}))
    groups = [" ".join(f"{k}={v}" for k, v in j.items() if k != key) for j in jobs]
    return key, [float(j[key]) for j in jobs], groups


class SweepTable(HydraCallback):
    """Hydra callback: after a multirun, gather every job's summary into sweep.md / sweep.csv."""

    def on_multirun_end(self, config, **kwargs) -> None:
        """Write and print the sweep table of `config.hydra.sweep.dir`."""
        path = write_sweep(config.hydra.sweep.dir)
        if path is not None:
            print(path.read_text())
            print(f"sweep table: {path}")
