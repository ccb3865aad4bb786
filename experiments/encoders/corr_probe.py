"""Probe (not a shipped encoder): a siamese CNN with an explicit correlation between the observation's
and the goal's 8x8 feature maps (per cell: best match and where it is, both ways), trained on the
pretraining pairs and targets of ignav.pretrain (fresh banks: 8 slots, one rebuilt every 10 steps,
64x64 views), measured every 250 steps on the 8 held-out val scenes' pairs.

Usage: python experiments/encoders/corr_probe.py <steps> <lr> <tag>   (one torch thread)
"""

import json
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ignav.data.pairs import PairConfig, PairSampler, build_bank
from ignav.models.pretrain import LOSS_WEIGHTS, OUTPUTS, pair_losses, pair_metrics


def main() -> None:
    torch.set_num_threads(1)
    steps = int(sys.argv[1])
    lr = float(sys.argv[2])
    tag = sys.argv[3]
    torch.manual_seed(0)
    S = 64

    class Corr(nn.Module):
        def __init__(self, c=48, dim=256):
            super().__init__()
            self.trunk = nn.Sequential(
                nn.Conv2d(3, 32, 4, 4),
                nn.ReLU(),
                nn.Conv2d(32, c, 3, 2, 1),
                nn.ReLU(),
                nn.Conv2d(c, c, 3, 1, 1),
            )  # 64 -> 8x8
            # per obs cell: max similarity over goal cells + the goal cell's (x, y) where it peaks (soft-argmax); same for goal cells
            self.out = nn.Sequential(nn.Linear(2 * 64 * 3 + 2 * c, dim), nn.LayerNorm(dim))
            ys, xs = torch.meshgrid(
                torch.linspace(-1, 1, 8), torch.linspace(-1, 1, 8), indexing="ij"
            )
            self.register_buffer("pos", torch.stack([xs.flatten(), ys.flatten()], -1))  # [64, 2]
            self.temp = nn.Parameter(torch.tensor(10.0))

        def embed(self, x):
            x = x.permute(0, 3, 1, 2).float() / 127.5 - 1
            f = self.trunk(x).flatten(2).transpose(1, 2)  # [B, 64, c]
            return F.normalize(f, dim=-1), f.mean(1)

        def forward(self, o, g):
            fo, mo = self.embed(o)
            fg, mg = self.embed(g)
            sim = fo @ fg.transpose(1, 2) * self.temp  # [B, 64 obs, 64 goal]
            a = sim.softmax(-1)
            b = sim.softmax(1)
            o_best = sim.max(-1).values / self.temp
            g_best = sim.max(1).values / self.temp  # [B,64]
            o_where = a @ self.pos  # [B,64,2] where in the goal each obs cell matches
            g_where = b.transpose(1, 2) @ self.pos  # where in obs each goal cell matches
            z = torch.cat([o_best, o_where.flatten(1), g_best, g_where.flatten(1), mo, mg], -1)
            return self.out(z)

    enc = Corr()
    head = nn.Sequential(nn.Linear(256, 256), nn.GELU(), nn.Linear(256, sum(OUTPUTS.values())))

    def split(y):
        out, i = {}, 0
        for k, n in OUTPUTS.items():
            out[k] = y[:, i : i + n].squeeze(-1) if n == 1 else y[:, i : i + n]
            i += n
        return out

    params = list(enc.parameters()) + list(head.parameters())
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=0.05)
    cfg = PairConfig(image_size=S, places=16)
    sampler = PairSampler(
        cfg, (0, 100000), slots=8, refresh_every=80, batch_size=64, retrieval=0, seed=0
    )
    evb = [build_bank(100000 + k, cfg, rng_seed=12345) for k in range(8)]

    def evaluate():
        enc.eval()
        outs = {k: [] for k in OUTPUTS}
        tg = {}
        with torch.no_grad():
            for b in evb:
                v, g = np.nonzero(b.category >= 0)
                o = split(
                    head(enc(torch.from_numpy(b.images[v]), torch.from_numpy(b.images[b.goals[g]])))
                )
                for k in OUTPUTS:
                    outs[k].append(o[k].numpy())
                for k, a in b.targets.items():
                    tg.setdefault(k, []).append(a[v, g])
        enc.train()
        o = {k: np.concatenate(v) for k, v in outs.items()}
        t = {k: np.concatenate(v) for k, v in tg.items()}
        m = pair_metrics(o, t)
        from ignav.models.pretrain import angle_error_deg

        dh = np.abs(np.degrees(t["dheading"]))
        vis = t["visible"] > 0.5
        err = angle_error_deg(o["bearing"], t["bearing"])
        sel = vis & (dh < 45)
        m["err_vis_dh45"] = float(err[sel].mean())
        m["ahead_vis_dh45"] = float(np.abs(np.degrees(t["bearing"][sel])).mean())
        tw = (t["stop"] > 0.5) & (t["geodesic"] < 0.5) & (dh < 30)
        m["twin_stop_recall"] = float(((o["stop"] > 0) & tw).sum() / tw.sum())
        return m

    t0 = time.time()
    sim = 0
    for step in range(steps):
        t = time.time()
        b = sampler.batch(step)
        sim += time.time() - t
        for gr in opt.param_groups:
            gr["lr"] = lr * min(1, (step + 1) / 100)
        im = torch.from_numpy(b.images)
        losses = pair_losses(
            split(head(enc(im[b.obs], im[b.goal]))),
            {k: torch.from_numpy(v) for k, v in b.targets.items()},
        )
        loss = sum(LOSS_WEIGHTS[k] * v for k, v in losses.items())
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        if (step + 1) % 250 == 0 or step + 1 == steps:
            m = evaluate()
            print(
                json.dumps(
                    {
                        "tag": tag,
                        "step": step + 1,
                        "s": round(time.time() - t0),
                        "sim_s": round(sim),
                        "loss": round(loss.item(), 3),
                        **{
                            k: round(m[k], 3)
                            for k in (
                                "bearing_err_visible_deg",
                                "bearing_err_visible_ahead_deg",
                                "err_vis_dh45",
                                "ahead_vis_dh45",
                                "bearing_side_acc_visible",
                                "stop_f1",
                                "stop_recall",
                                "twin_stop_recall",
                                "visible_f1",
                                "geodesic_median_err_m",
                            )
                        },
                    }
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
