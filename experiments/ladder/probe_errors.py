"""How the in-view probe's errors fall along the expert's test trajectories (camera_in_view_probe.sh).

    python experiments/ladder/probe_errors.py $IGNAV_ROOT/data/study_xnoise_fusedpt \
        $IGNAV_ROOT/outputs/probe/fused_s0 experiments/ladder/probe_errors.md

For each threshold, on every frame of the test split's expert episodes: recall and false alarms,
then how the errors cluster. A run is a stretch of consecutive frames of one episode. The mean run
of misses (frames with the goal in view that the probe calls out of view) and of false alarms is
set beside the mean run that errors drawn independently at the same rate would give (1 / (1 - p)
for a rate p among those frames, which is what the detector sweep assumed). "Recall at the end" is
the recall on each episode's last 3 frames, where the goal is near and the policy must stop.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from ignav.analysis.in_view_probe import detection_figures, split_data
from ignav.data.store import TrajectoryStore
from ignav.io import atomic_file
from ignav.models.in_view import load_probe

THRESHOLDS = (0.5, 0.7)


def runs(flags: np.ndarray, episode: np.ndarray) -> list[int]:
    """Lengths of the runs of True in `flags` [N], never across an episode boundary."""
    out, n = [], 0
    for i, f in enumerate(flags):
        if f and (n == 0 or episode[i] == episode[i - 1]):
            n += 1
        elif f:
            out.append(n)
            n = 1
        else:
            if n:
                out.append(n)
            n = 0
    if n:
        out.append(n)
    return out


def main(data: Path, probe_dir: Path, out: Path) -> None:
    manifest = probe_dir / "manifest.json"
    if not manifest.is_file():
        sys.exit(f"error: no probe at {probe_dir} (no manifest.json); run camera_in_view_probe.sh")
    if not (data / "test.zarr").exists():
        sys.exit(f"error: no test store {data / 'test.zarr'}")
    key = json.loads(manifest.read_text())["encoder_key"]
    probe, _ = load_probe(probe_dir, key)
    store = TrajectoryStore.open(data / "test.zarr")
    x, g, seen = split_data(store, key)
    episode = store.read_frames("episode_index", 0, store.num_frames)
    last = np.zeros(len(seen), bool)
    ends = np.r_[np.flatnonzero(np.diff(episode)), len(episode) - 1]
    for k in range(3):
        last[np.maximum(ends - k, 0)] = True
    lines = [
        f"Test split's expert frames: {len(seen)} frames of {store.num_episodes} episodes, "
        f"{100 * seen.mean():.1f}% with the goal in view; probe `{probe_dir.name}`.",
        "",
        "| threshold | recall | false alarms | mean run of misses (independent) "
        "| mean run of false alarms (independent) | recall at the end (last 3 frames, goal in view) |",
        "|---|---|---|---|---|---|",
    ]
    for t in THRESHOLDS:
        said = probe.in_view(x, g, t).numpy()
        f = detection_figures(said, seen)
        miss, fa = seen & ~said, ~seen & said
        p_miss, p_fa = 1 - f["recall"], f["false_alarm"]
        end = last & seen
        lines.append(
            f"| {t} | {f['recall']:.3f} | {p_fa:.3f} | {np.mean(runs(miss, episode)):.2f} "
            f"({1 / (1 - p_miss):.2f}) | {np.mean(runs(fa, episode)):.2f} ({1 / (1 - p_fa):.2f}) "
            f"| {(said & end).sum() / max(end.sum(), 1):.3f} ({end.sum()} frames) |"
        )
    with atomic_file(out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: probe_errors.py DATA_DIR PROBE_DIR OUT.md")
    torch.set_num_threads(1)
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]))
