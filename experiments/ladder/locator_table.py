"""Test success of the in-view rows against the errors of their goal locator (ignav.sim.locator).

    python experiments/ladder/locator_table.py $IGNAV_ROOT/outputs/ladder experiments/ladder

Two tables, each level pooled over the seeds (95% percentile bootstrap CI over the episode results,
per-seed successes beside it):

- privileged_in_view_noise.{md,csv} (privileged_in_view_noise.sh, privileged_in_view_bias.sh): row
  p4v's test_k2 (exact bearing), test_k2_noise<DEG> (a Gaussian error of std DEG degrees on the
  in-view goal's bearing, drawn afresh at every step: `eval.bearing_noise_deg`) and
  test_k2_bias<DEG> (one draw per episode, a constant bias: `eval.bearing_noise_kind=episode`). The
  mean absolute error of a Gaussian is 0.80 std: that column compares with the encoders' held-out
  bearing errors to a visible goal.
- privileged_detector.{md,csv} (privileged_detector.sh): rows p4i (the in-view bit alone) and p4b
  (bearing + bit), each with its test_k2 (exact), test_k2_miss<P> (a goal in view reads as out of
  view with probability 0.P per step: `eval.in_view_miss`), test_k2_fa<Q> (a goal out of view
  reads as in view with probability 0.Q per step: `eval.in_view_false_alarm`) and, for p4b,
  test_k2_bins<N> (the bearing as the centre of one of N bins across the view:
  `eval.bearing_bins`).
- camera_in_view.{md,csv} (camera_in_view_probe.sh, camera_in_view_trained.sh): the bit-only
  policies with the bit from the simulator or from the in-view probe (`eval.in_view_probe`):
  p4i's test_k2, test_k2_probe and test_k2_probe_t70 (the threshold chosen on val), and p4ip's
  test_k2 (trained and tested on the probe's bits).
- camera_in_view_threshold.{md,csv} (camera_in_view_threshold.sh): p4i with the probe at each
  threshold tried on the 192 val16 episodes (val16_k2_probe_t<T>, threshold 0.T).
"""

from __future__ import annotations

import csv
import math
import re
import sys
from pathlib import Path

from table import _ci, online_figures  # experiments/ladder/table.py

from ignav.io import atomic_file

DETECTOR = {
    "bins": ("bearing in N bins", "eval.bearing_bins", lambda v: int(v)),
    "miss": ("missed detections", "eval.in_view_miss", lambda v: float(f"0.{v}")),
    "fa": ("false alarms", "eval.in_view_false_alarm", lambda v: float(f"0.{v}")),
}


def _seeds(root: Path, row: str) -> list[Path]:
    return sorted(p for p in (root / row).glob("s*") if p.is_dir())


def _levels(seeds: list[Path], pattern: str) -> set[tuple[str, str]]:
    """(kind, value as written in the folder name) of every test_k2_<kind><value> folder."""
    return {
        (m[1], m[2])
        for p in seeds
        for d in p.glob("test_k2_*")
        if (m := re.fullmatch(rf"test_k2_({pattern})([\d.]+)", d.name))
    }


def _cells(o: dict) -> tuple[list[str], dict]:
    """The seeds, success, per-seed, SPL and failure cells of pooled figures, and their record."""
    per_seed = [v for _, v in o["per_seed"]]
    succ, spl, fails = o["success"], o["spl"], o["fails"]
    cells = [
        str(len(per_seed)),
        _ci(succ),
        ", ".join(f"{100 * s:.1f}" for s in per_seed),
        _ci(spl),
        ", ".join(f"{n} {c}" for n, c in fails.items() if c),
    ]
    record = {"seeds": len(per_seed), "n": o["n"], "success": succ[0],
              "success_ci_low": succ[1], "success_ci_high": succ[2], "spl": spl[0],
              **{f"fail_{n}": c for n, c in fails.items()}}  # fmt: skip
    return cells, record


def _write(out: Path, name: str, lines: list[str], records: list[dict]) -> None:
    with atomic_file(out / f"{name}.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_file(out / f"{name}.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
    print("\n".join(lines) + "\n")


def noise_table(root: Path, out: Path) -> bool:
    """privileged_in_view_noise.{md,csv}; False if p4v has no finished test."""
    seeds = _seeds(root, "p4v")
    found = {(kind, float(v)) for kind, v in _levels(seeds, "noise|bias")}
    levels = [("exact", 0.0), *sorted(found, key=lambda t: (t[0] != "noise", t[1]))]
    kinds = {"exact": "exact", "noise": "every step", "bias": "per episode (bias)"}
    lines = [
        "| error drawn | bearing error std (deg) | mean abs. error (deg) | seeds | k = 2 Success [95% CI] "
        "| per seed | SPL | failures (summed over seeds) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    records = []
    for kind, deg in levels:
        tag = "" if kind == "exact" else f"_{kind}{deg:g}"
        if (o := online_figures(seeds, f"test_k2{tag}")) is None:
            continue
        cells, record = _cells(o)
        mae = deg * math.sqrt(2 / math.pi)
        lines.append(f"| {kinds[kind]} | {deg:g} | {mae:.1f} | " + " | ".join(cells) + " |")
        records.append({"drawn": kind, "bearing_noise_deg": deg, "mean_abs_err_deg": mae, **record})
    if records:
        _write(out, "privileged_in_view_noise", lines, records)
    return bool(records)


def detector_table(root: Path, out: Path) -> bool:
    """privileged_detector.{md,csv}; False if neither p4i nor p4b has a finished test."""
    lines = [
        "| row | locator error | setting | seeds | k = 2 Success [95% CI] | per seed | SPL "
        "| failures (summed over seeds) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    records, order = [], list(DETECTOR)
    for row in ("p4i", "p4b"):
        seeds = _seeds(root, row)
        found = _levels(seeds, "|".join(DETECTOR))
        levels = [("exact", ""), *sorted(found, key=lambda t: (order.index(t[0]), float(t[1])))]
        for kind, value in levels:
            tag = "" if kind == "exact" else f"_{kind}{value}"
            if (o := online_figures(seeds, f"test_k2{tag}")) is None:
                continue
            what, key, parse = DETECTOR.get(kind, ("exact", "", str))
            setting = f"{key}={parse(value)}" if key else "–"
            cells, record = _cells(o)
            lines.append(f"| {row} | {what} | {setting} | " + " | ".join(cells) + " |")
            records.append({"row": row, "error": kind, "setting": setting, **record})
    if records:
        _write(out, "privileged_detector", lines, records)
    return bool(records)


CAMERA = [
    ("p4i", "test_k2", "the simulator's", "the simulator's (privileged)"),
    ("p4i", "test_k2_probe", "the simulator's", "the probe's (camera only)"),
    ("p4i", "test_k2_probe_t70", "the simulator's", "the probe's above 0.7, chosen on val"),
    ("p4ip", "test_k2", "the probe's", "the probe's (camera only)"),
]


def camera_table(root: Path, out: Path) -> bool:
    """camera_in_view.{md,csv}: the bit-only policies with the simulator's bit or the probe's."""
    lines = [
        "| row | in-view bit in training | in-view bit at test | seeds | k = 2 Success [95% CI] "
        "| per seed | SPL | failures (summed over seeds) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    records = []
    for row, folder, trained, tested in CAMERA:
        if (o := online_figures(_seeds(root, row), folder)) is None:
            continue
        cells, record = _cells(o)
        lines.append(f"| {row} | {trained} | {tested} | " + " | ".join(cells) + " |")
        records.append({"row": row, "trained_bit": trained, "test_bit": tested, **record})
    if records:
        _write(out, "camera_in_view", lines, records)
    return bool(records)


def threshold_table(root: Path, out: Path) -> bool:
    """camera_in_view_threshold.{md,csv}: p4i on val16 with the probe at each threshold tried."""
    seeds = _seeds(root, "p4i")
    found = sorted({int(m[1]) for p in seeds for d in p.glob("val16_k2_probe_t*")
                    if (m := re.fullmatch(r"val16_k2_probe_t(\d+)", d.name))})  # fmt: skip
    lines = [
        "| threshold | seeds | val16 k = 2 Success [95% CI] | per seed | SPL "
        "| failures (summed over seeds) |",
        "|---|---|---|---|---|---|",
    ]
    records = []
    for t in found:
        if (o := online_figures(seeds, f"val16_k2_probe_t{t}")) is None:
            continue
        cells, record = _cells(o)
        lines.append(f"| 0.{t} | " + " | ".join(cells) + " |")
        records.append({"threshold": t / 100, **record})
    if records:
        _write(out, "camera_in_view_threshold", lines, records)
    return bool(records)


def main(root: Path, out: Path) -> None:
    found = [noise_table(root, out), detector_table(root, out), camera_table(root, out)]
    found.append(threshold_table(root, out))
    if not any(found):
        sys.exit(f"error: no finished p4v, p4b, p4i or p4ip test runs under {root}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: locator_table.py ROOT OUT")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
