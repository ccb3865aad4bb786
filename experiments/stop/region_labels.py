"""STOP labels of the two expert stop regions on the same episodes (study val + test scenes).

    python experiments/stop/region_labels.py <pose data dir> <region data dir> > region_labels.md

Per split: episodes, mean steps per episode, STOP labels, the mean geodesic distance (m) and heading
offset (deg) at the STOP label, and how many frames of the `pose` expert lie inside the region
(r = 0.75 m, 30 deg: the states `region` labels STOP) but carry another label.
"""

import sys

import numpy as np

from ignav.data.distances import goal_distances
from ignav.data.store import TrajectoryStore
from ignav.sim.experts import StopRegion, heading_difference_deg, in_stop_region


def main() -> None:
    def stats(path, region):
        st = TrajectoryStore.open(path)
        ep = st.episodes
        labels = st.read_frames("expert_action", 0, st.num_frames)
        heading = st.read_frames("heading", 0, st.num_frames)
        gh = st.read_goals("heading", slice(None))
        d = goal_distances(st)
        e_of = np.repeat(np.arange(st.num_episodes), ep["num_steps"])
        stop = labels == 0
        inside = np.array(
            [in_stop_region(d[f], heading[f], gh[e_of[f]], region) for f in range(st.num_frames)]
        )
        offs = [heading_difference_deg(heading[f], gh[e_of[f]]) for f in np.flatnonzero(stop)]
        return {
            "episodes": st.num_episodes,
            "steps/ep": float(ep["num_steps"].mean()),
            "STOP labels": int(stop.sum()),
            "d at STOP (m)": float(d[stop].mean()),
            "heading off at STOP (deg)": float(np.mean(offs)),
            "in-region frames not STOP": int((inside & ~stop).sum()),
            "success": float(ep["expert_success"].mean()),
        }

    region = StopRegion(0.75, 30.0)
    cols = None
    for split in ("val", "test"):
        for name, root in (("pose", sys.argv[1]), ("region", sys.argv[2])):
            s = stats(f"{root}/{split}.zarr", region)
            if cols is None:
                cols = list(s)
                print("| split | stop_region | " + " | ".join(cols) + " |")
                print("|---|---|" + "---:|" * len(cols))
            cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in s.values()]
            print(f"| {split} | {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
