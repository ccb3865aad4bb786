"""Test success of the in-view rows against the errors of their goal locator (ignav.sim.locator).

    python experiments/ladder/locator_table.py $IGNAV_ROOT/outputs/ladder experiments/ladder

Four tables, each level pooled over the seeds (95% percentile bootstrap CI over the episode results,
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
- overlap_switch.{md,csv} (privileged_overlap_bit.sh, overlap_rows.sh, camera_overlap_probe.sh,
  oracle_stop.sh): which switch the explorer's labels turn on (the goal position in view, or the
  goal image's content: `data.expert.explorer.trigger=overlap`), which bit the policy gets, and
  how it stops: p4i, p4o, r4o, p4x's test_k2, p4x's test_k2_probe (the overlap probe's bit) and
  r4o, p4x and p4i's test_k2_oraclestop (`eval.stop=oracle`, a perfect stop) and
  test_k2_oracleview (`eval.stop=oracle_view`, a perfect stop facing the goal view).
- camera_stop.{md,csv} (stop_prob.sh, stop_detector.sh, oracle_stop.sh): the camera-only r4o with
  each stop rule: its own STOP (test_k2, the paper's `sample`), STOP once its STOP probability
  reaches P (test_k2_prob<P>, `eval.stop=prob`), STOP on the learned stop detector's word above
  threshold T (test_k2_det<T>, `eval.stop=detector`; test_k2_det2x<T>: for 2 consecutive
  steps, `eval.stop_detector.n=2`), and the two perfect stops; and
  camera_stop_val.{md,csv}: the same rules with every setting tried on the 192 val16 episodes
  (seed 0), where P and T were chosen, with camera_stop_val.png: success and the stop failures
  against P and T.
- camera_scan_val.{md,csv} (stop_scan.sh val): r4o with the detector at 0.5, alone and with a
  scan (a full circle in place, the detector reading every heading) where its STOP probability
  reaches P or the detector's reaches Q (`eval.stop_detector.scan_*`), on val16 seed 0;
  camera_scan.{md,csv} the test runs, if any.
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


def _levels(seeds: list[Path], pattern: str, prefix: str = "test_k2_") -> set[tuple[str, str]]:
    """(kind, value as written in the folder name) of every <prefix><kind><value> folder."""
    return {
        (m[1], m[2])
        for p in seeds
        for d in p.glob(f"{prefix}*")
        if (m := re.fullmatch(rf"{prefix}({pattern})([\d.]+)", d.name))
    }


def _table(out: Path, name: str, columns: list[str], rows, success: str = "k = 2") -> bool:
    """NAME.{md,csv} of the finished rows; False if none has finished. Each row is (its first
    cells, its record's first fields, the seeds' run folders, the test folder); the pooled
    figures follow as the seeds, success, per-seed, SPL and failure columns."""
    header = [*columns, "seeds", f"{success} Success [95% CI]", "per seed", "SPL",
              "failures (summed over seeds)"]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    records = []
    for first, head, seeds, folder in rows:
        if (o := online_figures(seeds, folder)) is None:
            continue
        per_seed = [v for _, v in o["per_seed"]]
        succ, spl, fails = o["success"], o["spl"], o["fails"]
        cells = [
            *first,
            str(len(per_seed)),
            _ci(succ),
            ", ".join(f"{100 * s:.1f}" for s in per_seed),
            _ci(spl),
            ", ".join(f"{n} {c}" for n, c in fails.items() if c),
        ]
        lines.append("| " + " | ".join(cells) + " |")
        records.append({**head, "seeds": len(per_seed), "n": o["n"], "success": succ[0],
                        "success_ci_low": succ[1], "success_ci_high": succ[2], "spl": spl[0],
                        **{f"fail_{n}": c for n, c in fails.items()}})  # fmt: skip
    if not records:
        return False
    with atomic_file(out / f"{name}.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_file(out / f"{name}.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
    print("\n".join(lines) + "\n")
    return True


def noise_table(root: Path, out: Path) -> bool:
    """privileged_in_view_noise.{md,csv}."""
    seeds = _seeds(root, "p4v")
    found = {(kind, float(v)) for kind, v in _levels(seeds, "noise|bias")}
    levels = [("exact", 0.0), *sorted(found, key=lambda t: (t[0] != "noise", t[1]))]
    kinds = {"exact": "exact", "noise": "every step", "bias": "per episode (bias)"}
    rows = []
    for kind, deg in levels:
        mae = deg * math.sqrt(2 / math.pi)
        head = {"drawn": kind, "bearing_noise_deg": deg, "mean_abs_err_deg": mae}
        tag = "" if kind == "exact" else f"_{kind}{deg:g}"
        rows.append(([kinds[kind], f"{deg:g}", f"{mae:.1f}"], head, seeds, f"test_k2{tag}"))
    columns = ["error drawn", "bearing error std (deg)", "mean abs. error (deg)"]
    return _table(out, "privileged_in_view_noise", columns, rows)


def detector_table(root: Path, out: Path) -> bool:
    """privileged_detector.{md,csv}."""
    rows, order = [], list(DETECTOR)
    for row in ("p4i", "p4b"):
        seeds = _seeds(root, row)
        found = _levels(seeds, "|".join(DETECTOR))
        levels = [("exact", ""), *sorted(found, key=lambda t: (order.index(t[0]), float(t[1])))]
        for kind, value in levels:
            what, key, parse = DETECTOR.get(kind, ("exact", "", str))
            setting = f"{key}={parse(value)}" if key else "–"
            tag = "" if kind == "exact" else f"_{kind}{value}"
            head = {"row": row, "error": kind, "setting": setting}
            rows.append(([row, what, setting], head, seeds, f"test_k2{tag}"))
    return _table(out, "privileged_detector", ["row", "locator error", "setting"], rows)


CAMERA = [
    ("p4i", "test_k2", "the simulator's", "the simulator's (privileged)"),
    ("p4i", "test_k2_probe", "the simulator's", "the probe's (camera only)"),
    ("p4i", "test_k2_probe_t70", "the simulator's", "the probe's above 0.7, chosen on val"),
    ("p4ip", "test_k2", "the probe's", "the probe's (camera only)"),
]


def camera_table(root: Path, out: Path) -> bool:
    """camera_in_view.{md,csv}: the bit-only policies with the simulator's bit or the probe's."""
    rows = [
        ([row, trained, tested], {"row": row, "trained_bit": trained, "test_bit": tested},
         _seeds(root, row), folder)
        for row, folder, trained, tested in CAMERA
    ]  # fmt: skip
    columns = ["row", "in-view bit in training", "in-view bit at test"]
    return _table(out, "camera_in_view", columns, rows)


OVERLAP = [  # (row, folder, the expert's switch, the bit in training -> at test, how it stops)
    ("p4i", "test_k2", "goal position in view", "position in view (simulator)", "its own"),
    ("p4o", "test_k2", "goal position in view", "content in view (simulator)", "its own"),
    ("r4o", "test_k2", "goal image's content in view", "none (camera only)", "its own"),
    ("p4x", "test_k2", "goal image's content in view", "content in view (simulator)", "its own"),
    ("p4x", "test_k2_probe", "goal image's content in view",
     "content in view: simulator -> the probe's (camera only)", "its own"),
    ("r4o", "test_k2_oraclestop", "goal image's content in view", "none (camera only)",
     "perfect (eval.stop=oracle)"),
    ("p4x", "test_k2_oraclestop", "goal image's content in view", "content in view (simulator)",
     "perfect (eval.stop=oracle)"),
    ("p4i", "test_k2_oraclestop", "goal position in view", "position in view (simulator)",
     "perfect (eval.stop=oracle)"),
    ("r4o", "test_k2_oracleview", "goal image's content in view", "none (camera only)",
     "perfect, facing the goal view (eval.stop=oracle_view)"),
    ("p4x", "test_k2_oracleview", "goal image's content in view", "content in view (simulator)",
     "perfect, facing the goal view (eval.stop=oracle_view)"),
    ("p4i", "test_k2_oracleview", "goal position in view", "position in view (simulator)",
     "perfect, facing the goal view (eval.stop=oracle_view)"),
]  # fmt: skip


def overlap_table(root: Path, out: Path) -> bool:
    """overlap_switch.{md,csv}: the expert's switch, the policy's bit and its stop, row by row."""
    rows = [
        ([row, switch, bit, stop], {"row": row, "folder": folder, "expert_switch": switch,
         "bit": bit, "stop": stop}, _seeds(root, row), folder)
        for row, folder, switch, bit, stop in OVERLAP
    ]  # fmt: skip
    columns = ["row", "the expert's switch", "the policy's bit", "STOP"]
    return _table(out, "overlap_switch", columns, rows)


def threshold_table(root: Path, out: Path) -> bool:
    """camera_in_view_threshold.{md,csv}: p4i on val16 with the probe at each threshold tried."""
    seeds = _seeds(root, "p4i")
    found = sorted(int(t) for _, t in _levels(seeds, "t", "val16_k2_probe_"))
    rows = [([f"0.{t}"], {"threshold": t / 100}, seeds, f"val16_k2_probe_t{t}") for t in found]
    return _table(out, "camera_in_view_threshold", ["threshold"], rows, success="val16 k = 2")


STOP_RULES = {  # folder kind -> (the rule, how to write its setting)
    "prob": ("its STOP probability >= P (eval.stop=prob)", "eval.stop_prob={}"),
    "det": ("the stop detector's word (eval.stop=detector)", "eval.stop_detector.threshold={}"),
    "det2x": (
        "the stop detector's word, 2 steps running (eval.stop=detector)",
        "eval.stop_detector.threshold={} n=2",
    ),
    "roomdet": (
        "sdroom24 (24 views of the goal's room per goal), 8000 steps",
        "eval.stop_detector.threshold={}",
    ),
    "room_s16000det": (
        "sdroom24 continued to 16000 steps",
        "eval.stop_detector.threshold={}",
    ),
}


def stop_tables(root: Path, out: Path) -> bool:
    """camera_stop.{md,csv} (test) and camera_stop_val.{md,csv} (val16): r4o's stop rules."""
    seeds, found = _seeds(root, "r4o"), False
    for split, name in (("test", "camera_stop"), ("val16", "camera_stop_val")):
        prefix = f"{split}_k2_"
        own = f"{split}_k2" if split == "test" else f"{split}_k2_sample"
        rows = [
            (["its own (eval.stop=sample)", "–"], {"rule": "sample", "setting": ""}, seeds, own)
        ]
        levels = sorted(
            _levels(seeds, "|".join(STOP_RULES), prefix), key=lambda t: (t[0], float(t[1]))
        )
        for kind, value in levels:
            rule, setting = STOP_RULES[kind][0], STOP_RULES[kind][1].format(value)
            rows.append(
                ([rule, setting], {"rule": kind, "setting": setting}, seeds, prefix + kind + value)
            )
        if split == "test":
            rows += [
                (["perfect, facing the goal view (eval.stop=oracle_view)", "–"],
                 {"rule": "oracle_view", "setting": ""}, seeds, "test_k2_oracleview"),
                (["perfect (eval.stop=oracle)", "–"], {"rule": "oracle", "setting": ""}, seeds,
                 "test_k2_oraclestop"),
            ]  # fmt: skip
        success = "k = 2" if split == "test" else "val16 k = 2"
        found |= _table(out, name, ["STOP on", "setting"], rows, success=success)
        if split == "val16" and levels:
            _plot_stop_sweep(seeds, levels, out / f"{name}.png")
    return found


SCAN_FOLDER = (  # <split>_k2_[roomdet<T>_]scan(oracle | <P>[_<Q>][_c<C>]): sd8000r at 0.5 or sdroom24 at T
    r"{split}_k2_(?:roomdet(?P<t>[\d.]+)_)?"
    r"scan(?:(?P<oracle>oracle)|(?P<p>[\d.]+)(?:_(?P<q>[\d.]+))?(?:_c(?P<c>\d+))?)"
)


def scan_tables(root: Path, out: Path) -> bool:
    """camera_scan_val.{md,csv} (val16) and camera_scan.{md,csv} (test): r4o with a stop detector,
    alone and with scans (stop_scan.sh: sd8000r at 0.5, folders <split>_k2_scan<P>_<Q>[_c<C>];
    stop_detector_room.sh scanval: sdroom24 at T, folders <split>_k2_roomdet<T>_scan<P>;
    stop_scan.sh oracle and oracle_test: the privileged trigger, folders <split>_k2_scanoracle
    and <split>_k2_roomdet0.35_scanoracle). Each detector's rows follow its rows alone; the
    privileged ones come last."""
    seeds, found = _seeds(root, "r4o"), False
    for split, name in (("val16", "camera_scan_val"), ("test", "camera_scan")):
        scans = {}  # folder -> its settings
        for d in (d for p in seeds for d in p.glob(f"{split}_k2_*scan*") if d.is_dir()):
            if m := re.fullmatch(SCAN_FOLDER.format(split=split), d.name):
                scans[d.name] = m.groupdict()
        rows, shown = [], set()
        for oracle, det in [(o, det) for o in (False, True) for det in ("sd8000r", "sdroom24")]:
            group = sorted(
                (f, g) for f, g in scans.items()
                if bool(g["oracle"]) == oracle and (det == "sdroom24") == bool(g["t"])
            )  # fmt: skip
            group.sort(key=lambda e: (float(e[1]["t"] or 0.5), float(e[1]["p"] or 0),
                                      float(e[1]["q"] or 0), int(e[1]["c"] or 8)))  # fmt: skip
            for t in sorted({g["t"] or "0.5" for _, g in group}, key=float):
                alone = f"{split}_k2_{'roomdet' if det == 'sdroom24' else 'det'}{t}"
                if alone not in shown:
                    shown.add(alone)
                    rows.append(([det, t, "–", "–", "–"], {"detector": det, "threshold": float(t),
                                 "policy_prob": 0, "detector_prob": 0, "cooldown": ""}, seeds,
                                 alone))  # fmt: skip
            for folder, g in group:
                t, p, q, c = g["t"] or "0.5", g["p"], g["q"], g["c"]
                trigger = ("privileged: wherever a STOP would succeed (scan_oracle)" if oracle
                           else p if float(p) else "off")  # fmt: skip
                cells = [det, t, trigger, q if q and float(q) else "off", c or "8"]
                head = {"detector": det, "threshold": float(t),
                        "policy_prob": "oracle" if oracle else float(p),
                        "detector_prob": float(q or 0), "cooldown": int(c or 8)}  # fmt: skip
                rows.append((cells, head, seeds, folder))
        if not rows:
            continue
        success = "k = 2" if split == "test" else "val16 k = 2"
        columns = ["detector", "threshold", "scan at policy STOP prob", "scan at detector prob",
                   "cooldown"]  # fmt: skip
        found |= _table(out, name, columns, rows, success=success)
    return found


def _plot_stop_sweep(seeds, levels, path: Path) -> None:
    """Success, premature stops and missed stops (% of episodes) against each rule's setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({k for k, _ in levels})
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.4), squeeze=False)
    for ax, kind in zip(axes[0], kinds, strict=True):
        xs, curves = [], {"success": [], "premature stops": [], "missed stops": []}
        for k, value in sorted(((k, v) for k, v in levels if k == kind), key=lambda t: float(t[1])):
            o = online_figures(seeds, f"val16_k2_{k}{value}")
            if o is None:
                continue
            n = o["n"]
            early = sum(c for f, c in o["fails"].items() if f.startswith("premature"))
            xs.append(float(value))
            curves["success"].append(100 * o["success"][0])
            curves["premature stops"].append(100 * early / n)
            curves["missed stops"].append(100 * o["fails"].get("missed_stop", 0) / n)
        for label, ys in curves.items():
            ax.plot(xs, ys, marker="o", label=label)
        ax.set_xlabel(STOP_RULES[kind][1].format("x").replace("=x", ""))
        ax.set_ylabel("% of the 192 val16 episodes")
        ax.set_title(STOP_RULES[kind][0], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def main(root: Path, out: Path) -> None:
    found = [noise_table(root, out), detector_table(root, out), camera_table(root, out)]
    found += [threshold_table(root, out), overlap_table(root, out), stop_tables(root, out)]
    found += [scan_tables(root, out)]
    if not any(found):
        sys.exit(f"error: no finished p4v, p4b, p4i or p4ip test runs under {root}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: locator_table.py ROOT OUT")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
