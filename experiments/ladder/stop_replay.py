"""What a stop detector saw along a run: replay an `ignav.evaluate` run of the detector rule step by
step and read the detector and the simulator at every observation.

    python experiments/ladder/stop_replay.py RUN_DIR EPISODES.json.gz DETECTOR_DIR

Prints, for RUN_DIR's episodes (replayed through its env by ignav.results.replay):
- the missed stops that came within the success distance but never into the STOP region
  (within 0.75 m, facing within 30 degrees: where the detector is trained to fire);
- the runs of 11 or more left turns the agent made (full circles in place);
- for "the detector's probability reached q within the last k steps" as a sign that the goal is
  within the success distance: its precision and recall over all steps, per k and q.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import torch

from ignav.models.stop_detector import load_detector
from ignav.results import replay
from ignav.sim.experts import StopRegion

WINDOWS, LEVELS = (1, 4, 8, 12), (0.1, 0.2, 0.3)


def detector_steps(run: Path, episodes: Path, detector_dir: Path) -> list[dict]:
    """Per episode: its result row, and per observation the detector's probability, whether the
    agent was in the STOP region and whether a STOP would succeed (ignav.results.replay)."""
    torch.set_num_threads(1)
    detector, _ = load_detector(detector_dir)
    region, out, views, in_region, near = StopRegion(), [], [], [], []

    def hook(rec, t, obs, env):
        views.append(obs["rgb"])
        in_region.append(env.in_stop_region(region))
        near.append(env.stop_would_succeed)
        if t < len(rec["actions"]) - 1:
            return
        goals = torch.from_numpy(np.stack([obs["goal_rgb"]] * len(views)))
        with torch.no_grad():
            p = detector.prob(torch.from_numpy(np.stack(views)), goals).numpy()
        out.append({"row": rec, "p": p, "in_region": np.array(in_region), "near": np.array(near)})
        views.clear(), in_region.clear(), near.clear()

    replay(run, hook, episodes_file=episodes)
    return out


def main(run: Path, episodes: Path, detector_dir: Path) -> None:
    eps = detector_steps(run, episodes, detector_dir)
    missed = [e for e in eps if e["row"]["failure"] == "missed_stop"]
    never = sum(1 for e in missed if e["near"].any() and not e["in_region"].any())
    print(f"{run.name}: {len(eps)} episodes, {len(missed)} missed stops, {never} of them within "
          "the success distance but never in the STOP region")  # fmt: skip
    circles = sum(len(re.findall("2{11,}", "".join(map(str, e["row"]["actions"])))) for e in eps)
    print(f"runs of 11 or more left turns: {circles}")
    print("| last k steps | q | precision for 'within the success distance' | recall |")
    print("|---|---|---|---|")
    for k in WINDOWS:
        for q in LEVELS:
            tp = fp = fn = 0
            for e in eps:
                p, near = e["p"], e["near"]
                recent = np.array([p[max(0, t - k + 1) : t + 1].max() for t in range(len(p))])
                said = recent >= q
                tp, fp, fn = (
                    tp + (said & near).sum(),
                    fp + (said & ~near).sum(),
                    fn + (~said & near).sum(),
                )
            print(f"| {k} | {q} | {tp / max(tp + fp, 1):.2f} | {tp / max(tp + fn, 1):.2f} |")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: stop_replay.py RUN_DIR EPISODES.json.gz DETECTOR_DIR")
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]))
