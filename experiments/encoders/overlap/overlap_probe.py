"""Is "the goal image's content is in view" easier for a camera to say than "the goal is in view"?

For each frame of r4's stores (study_xnoise_fusedpt: train, val, test), the view overlap with its
goal view (ignav.sim.visibility.view_overlap, 16 horizon columns), cached in $IGNAV_ROOT/outputs/
overlap/. Then in-view probes (ignav.models.in_view, the fitting loop of ignav.eval.in_view_probe)
are fitted on the frozen fused_cnn_gridhouse features with each label and compared on val and test.

Usage: python experiments/encoders/overlap/overlap_probe.py  (IGNAV_ROOT set)
"""

import os
import sys
from pathlib import Path

import numpy as np
import torch

from ignav.data.goal_view import goal_in_view_frames
from ignav.data.store import TrajectoryStore
from ignav.eval.in_view_probe import detection_figures, split_data
from ignav.models.in_view import InViewProbe
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.scenes import scene_config
from ignav.sim.visibility import surface_points, view_overlap

torch.set_num_threads(1)
ROOT = Path(os.environ["IGNAV_ROOT"])
DATA = ROOT / "data/study_xnoise_fusedpt"
CACHE = ROOT / "outputs/overlap"
KEY = "fused_cnn_gridhouse.pt-8e80f21a.fused-episode-goal.fp32.2b90746a"


def overlaps(store):
    sim = store.attrs["sim"]
    cfg = scene_config(sim)
    ep = store.episodes
    gp, gh = store.read_goals("position", slice(None)), store.read_goals("heading", slice(None))
    pos, hd = (
        store.read_frames("position", 0, store.num_frames),
        store.read_frames("heading", 0, store.num_frames),
    )
    out = np.zeros(store.num_frames, np.float32)
    for e in range(store.num_episodes):
        scene, _ = load_scene(str(ep["scene_id"][e]), cfg)
        ren = Renderer(scene, 64, 64, sim["hfov_deg"], sim["camera_height"])
        g = (float(gp[e][0]), float(gp[e][1]), float(gh[e]))
        pts = surface_points(ren.render_depth(*g)[32], *g, sim["hfov_deg"])
        s = int(ep["frame_start"][e])
        for f in range(s, s + int(ep["num_steps"][e])):
            out[f] = view_overlap(
                scene, float(pos[f, 0]), float(pos[f, 1]), float(hd[f]), pts, sim["hfov_deg"]
            )
    return out


def labels(split):
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"{split}.npz"
    if not path.exists():
        st = TrajectoryStore.open(DATA / f"{split}.zarr")
        np.savez(path, overlap=overlaps(st), in_view=goal_in_view_frames(st))
    d = np.load(path)
    return d["overlap"], d["in_view"]


def fit(xt, gt, yt, xv, gv, yv, epochs=15, seed=0):
    torch.manual_seed(seed)
    probe = InViewProbe(xt.shape[1], 256)
    probe.set_normalisation(torch.cat([xt, gt], dim=1))
    opt = torch.optim.AdamW(probe.parameters(), lr=1e-3, weight_decay=1e-2)
    target = torch.from_numpy(yt.astype(np.float32))
    gen = torch.Generator().manual_seed(seed)
    best, state = None, None
    for _ in range(epochs):
        probe.train()
        for idx in torch.randperm(len(xt), generator=gen).split(256):
            loss = torch.nn.functional.binary_cross_entropy_with_logits(
                probe(xt[idx], gt[idx]), target[idx]
            )
            opt.zero_grad(); loss.backward(); opt.step()  # fmt: skip
        probe.eval()
        f1 = detection_figures(probe.in_view(xv, gv).numpy(), yv)["f1"]
        if best is None or f1 > best:
            best, state = f1, {k: v.clone() for k, v in probe.state_dict().items()}
    probe.load_state_dict(state)
    return probe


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
        probe = fit(*data["train"], y["train"], *data["val"], y["val"])
        cells = []
        for s in ("val", "test"):
            with torch.no_grad():
                m = detection_figures(probe.in_view(*data[s]).numpy(), y[s])
            cells += [f"{m[k]:.3f}" for k in ("precision", "recall", "f1", "false_alarm")]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
