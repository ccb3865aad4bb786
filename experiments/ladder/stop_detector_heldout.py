"""Held-out figures of several stop detectors on the same pairs, beside their val16 success.

    python experiments/ladder/stop_detector_heldout.py OUT.md NAME=DETECTOR_DIR[@VAL16_RUN] ...

The pairs are the ones `python -m ignav.stop_detector` evaluates on with its default config (16
val-split scenes, eval seed 12345: per goal 16 near, 12 on the way in, 8 in the room, 4 anywhere),
so every detector is measured on the same 5,120 pairs whatever it was trained on. VAL16_RUN, a
finished `ignav.evaluate` run directory of r4o with that detector, adds its val16 success.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.data.stop_pairs import StopPairs, render_stop_pairs
from ignav.io import atomic_file
from ignav.models.pretrainer import scene_ranges
from ignav.models.stop_detector import load_detector
from ignav.models.stop_trainer import heldout_metrics, pair_config, region_of
from ignav.results import load_eval_run

ROOT = Path(__file__).parents[2]


def main(out: Path, specs: list[str]) -> None:
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("stop_detector", overrides=["data=study"])
    _, seeds = scene_ranges(cfg, section="detector")
    pcfg, region = pair_config(cfg), region_of(cfg)
    pairs = StopPairs.concat(
        [render_stop_pairs(s, pcfg, int(cfg.detector.eval.seed)) for s in seeds]
    )
    obs, goals = torch.from_numpy(pairs.obs), torch.from_numpy(pairs.goals[pairs.goal_index])
    header = ["detector", "AP", "P@0.5", "R@0.5", "success prec.@0.5", "far false alarms@0.5",
              "P@0.7", "R@0.7", "val16 success (threshold)"]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for spec in specs:
        name, rest = spec.split("=", 1)
        path, _, run = rest.partition("@")
        detector, _ = load_detector(path)
        m = heldout_metrics(detector.prob(obs, goals).numpy(), pairs, region, 1.0)
        val = "–"
        for r in filter(None, run.split(",")):
            run = load_eval_run(r)
            overall = run.overall()
            t = run.settings["stop_detector"].get("threshold", "?")
            val = (val if val != "–" else "") + f"{100 * overall['success']:.1f} ({t}) "
        cells = [name, f"{m['average_precision']:.3f}", f"{m['precision@0.5']:.3f}",
                 f"{m['recall@0.5']:.3f}", f"{m['success_precision@0.5']:.3f}",
                 f"{100 * m['far_false_alarm@0.5']:.2f}%", f"{m['precision@0.7']:.3f}",
                 f"{m['recall@0.7']:.3f}", val.strip()]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    text = f"Held-out pairs: {len(pairs)} on {len(seeds)} val-split scenes, {int(m['positives'])} inside the region.\n\n"
    with atomic_file(out) as tmp:
        tmp.write_text(text + "\n".join(lines) + "\n")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(Path(sys.argv[1]), sys.argv[2:])
