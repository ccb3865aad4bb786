"""`python -m ignav.analysis.localize`: a goal localiser on held-out (goal image, view) pairs.

    python -m ignav.analysis.localize                  # localizer=geometric, data=study, split=test
    python -m ignav.analysis.localize +localizer.verify_max=0.05 split=val

The pairs (`ignav.localize.pairs`) sit around the goals of a split's episodes, as `ignav.collect`
samples them for the `data` spec (no store needed), `views_per_goal` views each, with a fixed seed.
The in-view threshold (best F1 for shared content) and the confidence threshold (95% right and at
most 1% false alarms on the pairs sharing nothing, or the most precise) are chosen on the
`choose_on` split's pairs, then applied to `split`. Writes into the run folder:
`localize.md` (the table by overlap band, for goal images facing a wall and for blank ones, with the
chosen thresholds and pairs/s), `localize.csv` (the same rows), `pairs.csv` (every pair's truth and
estimate), `summary.json` and `localize.png` (bearing error by band against straight ahead, and
the confident answers' precision against coverage).
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from ignav.errors import exit_on_error
from ignav.io import atomic_file
from ignav.localize import localizer_from_config
from ignav.localize.pairs import TRUTH, Pairs, build_pairs, check_pairs_config
from ignav.localize.scoring import (
    band_rows,
    bearing_error_deg,
    choose_confidence_threshold,
    choose_in_view_threshold,
    false_alarms,
    right,
    rows_markdown,
)
from ignav.sim.visibility import OVERLAP_SEEN
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app


def _plot(path, pairs: Pairs, estimate, conf_threshold: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    err = bearing_error_deg(estimate, pairs.truth)
    prior = np.degrees(np.abs(pairs.truth["bearing"]))
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    grid = np.linspace(0, 90, 181)
    for lo, style in ((0.25, "-"), (0.5, "--")):
        m = pairs.truth["overlap"] >= lo - 1e-9
        if m.any():
            a.plot(
                grid,
                [(err[m] <= g).mean() for g in grid],
                style,
                label=f"localiser, overlap >= {lo:g} (n={m.sum()})",
            )
            a.plot(
                grid,
                [(prior[m] <= g).mean() for g in grid],
                style,
                color="grey",
                label=f"straight ahead, overlap >= {lo:g}",
            )
    a.set_xlabel("bearing error (deg)")
    a.set_ylabel("share of pairs")
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
    ok = right(estimate, pairs.truth)
    taus = np.linspace(0.0, 1.0, 101)
    cov, prec = [], []
    shared = pairs.truth["overlap"] >= 0.25 - 1e-9
    for t in taus:
        c = (estimate.confidence >= max(t, 1e-9)) & shared
        if not c.any():
            break
        cov.append(c[shared].mean())
        prec.append(ok[c].mean())
    b.plot(cov, prec, "-o", ms=2)
    c = estimate.confidence >= conf_threshold
    if c.any():
        b.plot(
            [c[shared].mean()],
            [ok[c].mean()],
            "r*",
            ms=10,
            label=f"chosen on val: {conf_threshold:g}",
        )
        b.legend(fontsize=7)
    b.set_xlabel("coverage of the pairs sharing >= 25%")
    b.set_ylabel("their confident answers right (10 deg, 25% range)")
    b.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def _alarms_line(alarms: dict) -> str:
    """The false alarms of both sets (`false_alarms`) in words."""
    (a, n), (b, m) = alarms["sharing_nothing"], alarms["out_of_view"]
    return (
        f"False alarms (confident answers): {a} of the {n} pairs sharing nothing "
        f"({a / max(n, 1):.2%}); {b} of the {m} out of view by shared content, sharing less "
        f"than {OVERLAP_SEEN:.0%} ({b / max(m, 1):.2%})."
    )


def run(cfg) -> dict:
    """Build both pair sets, choose the thresholds, score, write the files; the summary."""
    check_pairs_config(cfg)
    localizer = localizer_from_config(cfg.localizer, cfg.sim)
    out = Path(cfg.paths.output_dir)
    choose = build_pairs(cfg, cfg.choose_on, cfg.choose_views_per_goal)
    pairs = build_pairs(cfg, cfg.split, cfg.views_per_goal)
    localizer.estimate(pairs.goal_rgb[:1], pairs.rgb[:1])  # compile / load the kernels untimed
    est_choose = localizer.estimate(choose.goal_rgb, choose.rgb)
    start = time.perf_counter()
    estimate = localizer.estimate(pairs.goal_rgb, pairs.rgb)
    pairs_per_s = len(pairs) / (time.perf_counter() - start)
    t_view = choose_in_view_threshold(est_choose, choose.truth)
    t_conf = choose_confidence_threshold(est_choose, choose.truth)
    rows = band_rows(estimate, pairs.truth, t_view, t_conf)
    alarms = false_alarms(estimate, pairs.truth, t_conf)
    settings = {
        "name": localizer.name,
        "camera": asdict(localizer.camera),
        **asdict(localizer.config),
    }
    summary = {
        "localizer": settings,
        "data": str(cfg.data.name),
        "split": str(cfg.split),
        "pairs": len(pairs),
        "scenes": len(np.unique(pairs.scene_seed)),
        "seed": int(cfg.seed),
        "chosen_on": {"split": str(cfg.choose_on), "pairs": len(choose)},
        "in_view_threshold": t_view,
        "confidence_threshold": t_conf,
        "pairs_per_s": pairs_per_s,
        "false_alarms": alarms,
        "rows": rows,
    }
    md = (
        f"# Goal localiser `{settings['name']}` on {len(pairs)} {cfg.split}-split pairs "
        f"({summary['scenes']} scenes of `{cfg.data.name}`, seed {cfg.seed})\n\n"
        f"Thresholds chosen on {len(choose)} {cfg.choose_on}-split pairs: in view above "
        f"{t_view:.3f}, confident from {t_conf:.2f}. One core: {pairs_per_s:.0f} pairs/s.\n"
        "In view = sharing >= 25% of the goal image's horizon surfaces (AUC by the frustum "
        "label beside it). Bearing over every pair of a band (no fix: straight ahead). "
        "Confident right = bearing within 10 deg and range within 25%; in the `overlap 0` band, "
        "`confident` is the false-alarm rate.\n"
        + _alarms_line(alarms)
        + "\n\n"
        + rows_markdown(rows)
        + "\n"
    )
    with atomic_file(out / "localize.md") as tmp:
        tmp.write_text(md)
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k != "band", k != "n", k))
    with atomic_file(out / "localize.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    with atomic_file(out / "pairs.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene_seed", "goal_x", "goal_y", "goal_heading", "x", "y", "heading", *TRUTH,
                    "est_in_view", "est_bearing", "est_range", "est_confidence"])  # fmt: skip
        for i in range(len(pairs)):
            w.writerow([int(pairs.scene_seed[i]), *pairs.goal_pose[i].round(4), *pairs.pose[i].round(4),
                        *[pairs.truth[k][i] for k in TRUTH], estimate.in_view[i], estimate.bearing[i],
                        estimate.range[i], estimate.confidence[i]])  # fmt: skip
    with atomic_file(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2))
    _plot(out / "localize.png", pairs, estimate, t_conf)
    print(md)
    print(f"wrote {out}/localize.{{md,csv,png}}, pairs.csv, summary.json")
    return summary


@hydra_app("../conf", "localize")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        run(cfg)


if __name__ == "__main__":
    main()
