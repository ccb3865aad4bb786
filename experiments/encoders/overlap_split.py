"""Held-out pair metrics of a pretraining checkpoint by view overlap: the share of the goal view's
surface points (16 columns at the horizon, from its depth) that the observation sees.

Usage: python experiments/encoders/overlap_split.py <out_dir>/checkpoint.pt <the pretraining's overrides...>
"""

import math
import sys
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

import ignav.models.pretrainer as P
import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.data.pairs import build_bank
from ignav.models.pretrain import angle_error_deg
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene
from ignav.sim.visibility import in_view


def main() -> None:
    torch.set_num_threads(1)
    ckpt, overrides = sys.argv[1], sys.argv[2:]
    with initialize_config_dir(
        config_dir=str(Path(__file__).resolve().parents[2] / "conf"), version_base="1.3"
    ):
        cfg = compose("pretrain", overrides=overrides)
    enc, head = P.build_pretrain_model(cfg)
    st = torch.load(ckpt, weights_only=False)
    enc.model.load_state_dict(st["encoder"])
    head.load_state_dict(st["head"])
    _, seeds = P.scene_ranges(cfg)
    pc = P.pretrain_pair_config(cfg)
    COLS = 16

    def surface_points(scene, ren, x, y, h):
        d = ren.render_depth(x, y, h)[ren.height // 2]  # horizon row, perpendicular depth
        cols = np.linspace(0, ren.width - 1, COLS).astype(int)
        f = (ren.width / 2) / math.tan(math.radians(pc.hfov_deg) / 2)
        pts = []
        for c in cols:
            off = math.atan2((ren.width / 2 - 0.5 - c), f)  # positive: left
            r = float(d[c]) / math.cos(off) - 0.08  # just in front of the surface
            a = h + off
            pts.append((x + r * math.cos(a), y + r * math.sin(a)))
        return pts

    out_rows = []
    with torch.no_grad():
        for s in seeds:
            b = build_bank(s, pc, rng_seed=12345)
            scene = make_scene(int(s), pc.scene)
            ren = Renderer(scene, 64, 64, pc.hfov_deg, camera_height=pc.camera_height)
            v, g = np.nonzero(b.category >= 0)
            out, _ = P.pair_outputs(enc, head, b.images, v, b.goals[g], False)
            surf = {
                gi: surface_points(scene, ren, *b.poses[b.goals[gi]]) for gi in range(len(b.goals))
            }
            ov = np.array(
                [
                    np.mean(
                        [
                            in_view(scene, *b.poses[vi], px, py, hfov_deg=pc.hfov_deg)
                            for px, py in surf[gi]
                        ]
                    )
                    for vi, gi in zip(v, g)
                ]
            )
            t = {k: a[v, g] for k, a in b.targets.items()}
            out_rows.append((out["bearing"].numpy(), out["stop"].numpy(), t, ov))
    bear = np.concatenate([r[0] for r in out_rows])
    t = {k: np.concatenate([r[2][k] for r in out_rows]) for k in out_rows[0][2]}
    ov = np.concatenate([r[3] for r in out_rows])
    err = angle_error_deg(bear, t["bearing"])
    ahead = np.abs(np.degrees(t["bearing"]))
    side = np.sign(np.arctan2(bear[:, 1], bear[:, 0])) == np.sign(t["bearing"])
    vis = t["visible"] > 0.5
    print(f"checkpoint step {st['step']}; pairs {len(ov)}")
    print("| pairs | overlap | n | bearing err (deg) | always-ahead err | side acc |")
    print("|---|---|---|---|---|---|")
    for vname, vm in (("goal in view", vis), ("all", np.ones_like(vis))):
        for lo, hi in ((0, 1e-9), (1e-9, 0.25), (0.25, 0.5), (0.5, 1.01)):
            m = vm & (ov >= lo) & (ov < hi)
            if m.sum():
                lab = "0" if hi < 1e-6 else f"({lo:.2f}, {min(hi, 1):.2f}]"
                print(
                    f"| {vname} | {lab} | {m.sum()} | {err[m].mean():.1f} | {ahead[m].mean():.1f} | {side[m].mean():.3f} |"
                )


if __name__ == "__main__":
    main()
