"""Row p4v's test success against the error of its goal locator (privileged_in_view_noise.sh).

    python experiments/ladder/inview_noise_table.py $IGNAV_ROOT/outputs/ladder experiments/ladder

Reads $ROOT/p4v/s*/test_k2 (exact bearing), test_k2_noise<DEG> (a Gaussian error of std DEG
degrees on the in-view goal's bearing, drawn afresh at every step: `eval.bearing_noise_deg`) and
test_k2_bias<DEG> (one draw per episode, a constant bias: `eval.bearing_noise_kind=episode`), pools
each noise level over the seeds (95% percentile bootstrap CI over the episode results, per-seed successes
beside it), and writes privileged_in_view_noise.{md,csv}. The mean absolute error of a Gaussian is
0.80 std: that column compares with the encoders' held-out bearing errors to a visible goal.
"""

from __future__ import annotations

import csv
import math
import re
import sys
from pathlib import Path

from table import _ci, online_figures  # experiments/ladder/table.py

from ignav.io import atomic_file


def main(root: Path, out: Path) -> None:
    seeds = sorted(p for p in (root / "p4v").glob("s*") if p.is_dir())
    found = {
        (m[1], float(m[2]))
        for p in seeds
        for d in p.glob("test_k2_*")
        if (m := re.fullmatch(r"test_k2_(noise|bias)([\d.]+)", d.name))
    }
    levels = [("exact", 0.0)] + sorted(found, key=lambda t: (t[0] != "noise", t[1]))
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
        per_seed = [v for _, v in o["per_seed"]]
        succ, spl, fails = o["success"], o["spl"], o["fails"]
        mae = deg * math.sqrt(2 / math.pi)
        lines.append(
            f"| {kinds[kind]} | {deg:g} | {mae:.1f} | {len(per_seed)} | {_ci(succ)} | "
            + ", ".join(f"{100 * s:.1f}" for s in per_seed)
            + f" | {_ci(spl)} | " + ", ".join(f"{n} {c}" for n, c in fails.items() if c) + " |"
        )
        records.append({"drawn": kind, "bearing_noise_deg": deg, "mean_abs_err_deg": mae, "seeds": len(per_seed),
                        "n": o["n"], "success": succ[0], "success_ci_low": succ[1],
                        "success_ci_high": succ[2], "spl": spl[0],
                        **{f"fail_{n}": c for n, c in fails.items()}})  # fmt: skip
    if not records:
        sys.exit(f"error: no finished p4v test runs under {root}")
    with atomic_file(out / "privileged_in_view_noise.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_file(out / "privileged_in_view_noise.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
    print("\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: inview_noise_table.py ROOT OUT")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
