"""Is "the goal image's content is in view" easier for a camera to say than "the goal is in view"?

For each frame of r4's stores (study_xnoise_fusedpt: train, val, test), the view overlap with its
goal view (ignav.data.goal_view.goal_overlap_frames), cached in $IGNAV_ROOT/outputs/overlap/. Then in-view probes (ignav.analysis.in_view_probe.fit_probe)
are fitted on the frozen fused_cnn_gridhouse features with each label and compared on val and test.

Usage: python experiments/encoders/overlap/overlap_probe.py  (IGNAV_ROOT set)
"""

import os
import sys
from pathlib import Path

import numpy as np
import torch

from ignav.analysis.in_view_probe import detection_figures, fit_probe, split_data
from ignav.data.goal_view import goal_in_view_frames, goal_overlap_frames
from ignav.data.store import TrajectoryStore

torch.set_num_threads(1)
ROOT = Path(os.environ["IGNAV_ROOT"])
DATA = ROOT / "data/study_xnoise_fusedpt"
CACHE = ROOT / "outputs/overlap"
KEY = "fused_cnn_gridhouse.pt-8e80f21a.fused-episode-goal.fp32.2b90746a"


def labels(split):
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"{split}.npz"
    if not path.exists():
        st = TrajectoryStore.open(DATA / f"{split}.zarr")
        np.savez(path, overlap=goal_overlap_frames(st), in_view=goal_in_view_frames(st))
    d = np.load(path)
    return d["overlap"], d["in_view"]


def main():
    lab = {s: labels(s) for s in ("train", "val", "test")}
    for s, (ov, iv) in lab.items():
        print(
            f"{s}: {len(ov)} frames; in view {iv.mean():.3f}; overlap>0 {(ov > 0).mean():.3f}, "
            f">=0.25 {(ov >= 0.25).mean():.3f}, >=0.5 {(ov >= 0.5).mean():.3f}; "
            f"in-view frames with overlap 0: {(ov[iv] == 0).mean():.3f}; overlap>=0.5 frames in view: {iv[ov >= 0.5].mean():.3f}"
        )
    if "--labels-only" in sys.argv:
        return
    data = {s: split_data(TrajectoryStore.open(DATA / f"{s}.zarr"), KEY)[:2] for s in lab}
    print(
        "| label | val precision | val recall | val F1 | val false alarms | test precision | test recall | test F1 | test false alarms |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, rule in (
        ("in view", lambda ov, iv: iv),
        ("overlap >= 0.25", lambda ov, iv: ov >= 0.25),
        ("overlap >= 0.5", lambda ov, iv: ov >= 0.5),
    ):
        y = {s: rule(*lab[s]) for s in lab}
        probe = fit_probe((*data["train"], y["train"]), (*data["val"], y["val"]))[0]
        cells = []
        for s in ("val", "test"):
            with torch.no_grad():
                m = detection_figures(probe.in_view(*data[s]).numpy(), y[s])
            cells += [f"{m[k]:.3f}" for k in ("precision", "recall", "f1", "false_alarm")]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
