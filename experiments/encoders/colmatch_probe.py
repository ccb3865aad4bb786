"""Probe: does dense, per-column supervision teach a small CNN the goal's relative pose?

Every pretraining of issue 10 regressed the goal's bearing from one pooled feature per pair and
stayed at the "straight ahead" prior (22.0 deg on the held-out goal-in-view pairs). GridHouse is a
column renderer, so the simulator knows, for every column of the goal view, which surface point it
shows and where (and whether) the observation sees that point. This probe trains on exactly that:

- a shared per-image CNN gives 32 column features and each column's (log) horizon depth;
- a cost volume between goal and observation columns, plus a "not seen" logit per goal column, is
  trained with cross-entropy on the observation column that shows the goal column's surface point;
- the goal's pose then follows from geometry, not from a regression head: each confident match
  gives a 2-D point in both camera frames (column angle x predicted depth), and a weighted
  Procrustes fit gives the goal camera's position in the observation frame, hence its bearing.

Held-out figures use the same 8 val-split scenes and bank seed (12345) as the issue's tables
(experiments/encoders/README.md): 10,112 pairs, 723 with the goal in view. Not a shipped encoder.

Usage: [COLMATCH_ARCH=cross COLMATCH_LOSS=split COLMATCH_BATCH=banks COLMATCH_INIT=W.pt] \
       python experiments/encoders/colmatch_probe.py OUT.jsonl [steps] [eval_every]
       python experiments/encoders/colmatch_probe.py eval OUT.pt
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir
from torch import nn

import ignav.models.pretrainer as P
import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.data.pairs import ROLES, build_bank
from ignav.errors import IgnavError, exit_on_error
from ignav.io import atomic_file
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene

COLS = 32  # feature columns; the 64-px image's columns 2k, 2k+1 make column k
NONE = COLS  # class of "this goal column's point is not in the observation's view"
W = 64
LOSS = os.environ.get("COLMATCH_LOSS", "joint")  # joint | split (see Probe.step)
ARCH = os.environ.get("COLMATCH_ARCH", "local")  # local | cross (see ColNet)
PAIRS = os.environ.get("COLMATCH_PAIRS", "mixed")  # mixed | twin (a sanity run: twins only)
# pairs: 64 pairs a step, each with its own two images; banks: all views of 2 banks encoded once
# a step and 192 pairs among them (two thirds sharing >= 3 columns)
BATCH = os.environ.get("COLMATCH_BATCH", "pairs")


def horizon_depth(scene, pc, poses: np.ndarray) -> np.ndarray:
    """Perpendicular depth [V, COLS] at the horizon, one ray per feature column's centre."""
    ren = Renderer(scene, COLS, 2, pc.hfov_deg, camera_height=pc.camera_height)
    return np.stack([ren.render_depth(x, y, h)[1] for x, y, h in poses])


def column_slopes(hfov_deg: float) -> np.ndarray:
    """tan of each feature column's ray angle (positive: left): y = depth * slope."""
    f = (W / 2) / math.tan(math.radians(hfov_deg) / 2)
    u = 2 * np.arange(COLS) + 1.0  # column centres in 64-px image coordinates
    return (W / 2 - u) / f


def match_targets(bank, depth, v, g, slopes, tan_half):
    """Per pair (v[n], goal column g[n]) and goal feature column k: the observation column that
    shows the goal column's surface point, or NONE. Returns int64 [N, COLS]."""
    gp = bank.poses[bank.goals[g]]  # [N,3]
    op = bank.poses[v]
    gd = depth[bank.goals[g]]  # [N,COLS]
    # goal-frame points -> world -> observation frame
    qx, qy = gd, gd * slopes[None]
    c, s = np.cos(gp[:, 2:3]), np.sin(gp[:, 2:3])
    wx, wy = gp[:, :1] + c * qx - s * qy, gp[:, 1:2] + s * qx + c * qy
    ex, ey = wx - op[:, :1], wy - op[:, 1:2]
    co, so = np.cos(op[:, 2:3]), np.sin(op[:, 2:3])
    px, py = co * ex + so * ey, -so * ex + co * ey
    ok = px > 0.05
    slope = np.where(ok, py / np.maximum(px, 1e-6), 0.0)
    ok &= np.abs(slope) < tan_half
    f = (W / 2) / tan_half
    u = W / 2 - f * slope
    j = np.clip(np.floor(u / 2).astype(np.int64), 0, COLS - 1)
    od = np.take_along_axis(depth[v], j, axis=1)
    ok &= np.abs(od - px) < 0.15 + 0.05 * px  # not hidden behind something nearer
    return np.where(ok, j, NONE)


class ColNet(nn.Module):
    """uint8 [B,64,64,3] -> column features [B,C,COLS], log depth [B,COLS], not-seen logit."""

    def __init__(self, c: int = 64):
        super().__init__()
        act = nn.ReLU(inplace=True)
        self.conv = nn.Sequential(
            nn.Conv2d(3, 32, 3, 2, 1), act,  # 32x32
            nn.Conv2d(32, 64, 3, (2, 1), 1), act,  # 16x32
            nn.Conv2d(64, 64, 3, (2, 1), 1), act,  # 8x32
            nn.Conv2d(64, 96, 3, (2, 1), 1), act,  # 4x32
        )  # fmt: skip
        self.mix = nn.Sequential(
            nn.Conv1d(384, 128, 1), act, nn.Conv1d(128, 128, 5, padding=2), act
        )
        self.feat = nn.Conv1d(128, c, 1)
        self.depth = nn.Conv1d(128, 1, 1)
        self.none = nn.Conv1d(128, 1, 1)
        self.scale = nn.Parameter(torch.tensor(math.log(10.0)))

        if ARCH == "cross":  # columns attend to their own image, then to the other image's
            self.pos = nn.Parameter(torch.zeros(1, COLS, 128))
            layer = lambda: nn.TransformerEncoderLayer(128, 4, 256, 0.0, batch_first=True)  # noqa: E731
            self.own = nn.ModuleList([layer() for _ in range(2)])
            self.other = nn.ModuleList(
                [nn.MultiheadAttention(128, 4, batch_first=True) for _ in range(2)]
            )
            self.norms = nn.ModuleList([nn.LayerNorm(128) for _ in range(2)])

    def columns(self, images: torch.Tensor) -> torch.Tensor:
        x = images.permute(0, 3, 1, 2).float() / 127.5 - 1.0
        h = self.conv(x)  # [B,96,4,COLS]
        return self.mix(h.flatten(1, 2))  # [B,128,COLS]

    def forward(self, images: torch.Tensor):
        """Per image: features, log depth, not-seen logit (the local architecture)."""
        h = self.columns(images)
        return F.normalize(self.feat(h), dim=1), self.depth(h)[:, 0], self.none(h)[:, 0]

    def pair(self, obs: torch.Tensor, goal: torch.Tensor):
        """(obs features, goal features, obs log depth, goal log depth, goal not-seen logit)."""
        n = len(obs)
        h = self.columns(torch.cat([obs, goal]))
        depth = self.depth(h)[:, 0]
        return self._pair(h, n, depth)

    def pair_columns(self, ho: torch.Tensor, hg: torch.Tensor):
        """(obs features, goal features, goal not-seen logit) from column tensors [n,128,COLS]."""
        n = len(ho)
        f_o, f_g, _, _, none = self._pair(torch.cat([ho, hg]), n, None)
        return f_o, f_g, none

    def _pair(self, h: torch.Tensor, n: int, depth):
        if ARCH == "cross":
            z = h.transpose(1, 2) + self.pos  # [2n, COLS, 128]
            for own, other, norm in zip(self.own, self.other, self.norms, strict=True):
                z = own(z)
                swap = torch.cat([z[n:], z[:n]])  # each image's partner
                z = norm(z + other(z, swap, swap, need_weights=False)[0])
            h = z.transpose(1, 2)
        f = F.normalize(self.feat(h), dim=1)
        d_o, d_g = (None, None) if depth is None else (depth[:n], depth[n:])
        return f[:n], f[n:], d_o, d_g, self.none(h)[n:, 0]


def match_logits(net, fo, fg, none_g):
    """[N, COLS(goal), COLS+1(obs columns, then not seen)]."""
    cost = torch.einsum("nck,ncj->nkj", fg, fo) * net.scale.exp()
    return torch.cat([cost, none_g[:, :, None]], dim=2)


def procrustes_bearing(q, p, w, refits: int = 2, sigma: float = 0.3):
    """Goal camera bearing in the observation frame from matched points q (goal frame) -> p
    (observation frame), weights w; [N,K,2] each. Returns (bearing [N], ok [N]).

    After the weighted least-squares fit, `refits` rounds down-weight each match by its residual
    (Cauchy weights, scale `sigma` metres), so that a few confident wrong matches do not decide
    the pose."""
    phi, tx, ty, ok = _procrustes(q, p, w)
    for _ in range(refits):
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        rx = p[..., 0] - (c * q[..., 0] - s * q[..., 1] + tx[:, None])
        ry = p[..., 1] - (s * q[..., 0] + c * q[..., 1] + ty[:, None])
        robust = w / (1.0 + (rx**2 + ry**2) / sigma**2)
        phi, tx, ty, _ = _procrustes(q, p, robust)
    return np.arctan2(ty, tx), ok


def _procrustes(q, p, w):
    """Weighted 2-D rigid fit p ~ R(phi) q + t: (phi, tx, ty, ok) per pair."""
    ws = w.sum(1, keepdims=True)
    ok = (w > 0).sum(1) >= 2
    ws = np.where(ws > 0, ws, 1.0)
    qm = (w[..., None] * q).sum(1) / ws
    pm = (w[..., None] * p).sum(1) / ws
    qc, pc = q - qm[:, None], p - pm[:, None]
    h00 = (w * qc[..., 0] * pc[..., 0]).sum(1)
    h11 = (w * qc[..., 1] * pc[..., 1]).sum(1)
    h01 = (w * qc[..., 0] * pc[..., 1]).sum(1)
    h10 = (w * qc[..., 1] * pc[..., 0]).sum(1)
    phi = np.arctan2(h01 - h10, h00 + h11)
    c, s = np.cos(phi), np.sin(phi)
    tx = pm[:, 0] - (c * qm[:, 0] - s * qm[:, 1])
    ty = pm[:, 1] - (s * qm[:, 0] + c * qm[:, 1])
    return phi, tx, ty, ok


def wrap_deg(a):
    return np.abs(np.degrees(np.arctan2(np.sin(a), np.cos(a))))


class Probe:
    def __init__(self, steps: int):
        with initialize_config_dir(
            config_dir=str(Path(__file__).resolve().parents[2] / "conf"), version_base="1.3"
        ):
            cfg = compose("pretrain", overrides=["+experiment=pretrain_fused_cnn", "data=study"])
        self.pc = P.pretrain_pair_config(cfg)
        (self.lo, self.hi), self.eval_seeds = P.scene_ranges(cfg)
        self.slopes = column_slopes(self.pc.hfov_deg)
        self.tan_half = math.tan(math.radians(self.pc.hfov_deg) / 2)
        torch.manual_seed(0)
        self.net = ColNet()
        self.opt = torch.optim.AdamW(self.net.parameters(), lr=2e-3, weight_decay=0.01)
        self.sched = torch.optim.lr_scheduler.OneCycleLR(
            self.opt, 2e-3, total_steps=steps, pct_start=0.05 if steps >= 100 else 0.3
        )
        self.rng = np.random.default_rng(0)

    def bank(self, seed: int, rng_seed: int):
        b = build_bank(seed, self.pc, rng_seed=rng_seed)
        return b, horizon_depth(make_scene(int(seed), self.pc.scene), self.pc, b.poses)

    def batch(self, banks, n: int = 64):
        """n pairs, half of them drawn from pairs that share >= 3 columns."""
        obs, goal, tgt, dep = [], [], [], []
        for i in range(n):
            b, d, overlap = banks[self.rng.integers(len(banks))]
            share = 1 if PAIRS == "twin" else 2
            pool = overlap if (i % share == 0 and len(overlap[0])) else np.nonzero(b.category >= 0)
            k = self.rng.integers(len(pool[0]))
            v, g = pool[0][k], pool[1][k]
            obs.append(b.images[v])
            goal.append(b.images[b.goals[g]])
            tgt.append(
                match_targets(b, d, np.array([v]), np.array([g]), self.slopes, self.tan_half)[0]
            )
            dep.append((d[v], d[b.goals[g]]))
        dep = np.array(dep, np.float32)
        return (torch.from_numpy(np.stack(obs)), torch.from_numpy(np.stack(goal)),
                torch.from_numpy(np.stack(tgt)), torch.from_numpy(dep))  # fmt: skip

    def train_bank(self, seed: int, rng_seed: int):
        b, d = self.bank(seed, rng_seed)
        v, g = np.nonzero(b.category >= 0)
        t = match_targets(b, d, v, g, self.slopes, self.tan_half)
        many = (t < NONE).sum(1) >= 3
        if PAIRS == "twin":  # each place's twin with its own goal
            many &= (b.roles[v] == ROLES.index("twin")) & (b.place[v] == g)
        return b, d, (v[many], g[many])

    def bank_batch(self, banks, n: int = 192):
        """All views of 2 banks, and n pairs among them: (images, obs idx, goal idx, targets, depth)."""
        two = self.rng.choice(len(banks), 2, replace=False)
        images, depth, obs, goal, tgt, base = [], [], [], [], [], 0
        for k in two:
            b, d, overlap = banks[k]
            m = n // 2
            pv, pg = [], []
            for j in range(m):
                pool = overlap if (j % 3 != 0 and len(overlap[0])) else np.nonzero(b.category >= 0)
                r = self.rng.integers(len(pool[0]))
                pv.append(pool[0][r]), pg.append(pool[1][r])
            pv, pg = np.array(pv), np.array(pg)
            tgt.append(match_targets(b, d, pv, pg, self.slopes, self.tan_half))
            obs.append(base + pv), goal.append(base + b.goals[pg])
            images.append(b.images), depth.append(d)
            base += len(b.images)
        cat = np.concatenate
        return (torch.from_numpy(cat(images)), torch.from_numpy(cat(obs)), torch.from_numpy(cat(goal)),
                torch.from_numpy(cat(tgt)), torch.from_numpy(cat(depth).astype(np.float32)))  # fmt: skip

    def step(self, banks) -> dict:
        if BATCH == "banks":
            imgs, io, ig, t, dep = self.bank_batch(banks)
            h = self.net.columns(imgs)
            ld, true_depth = self.net.depth(h)[:, 0], dep
            fo, fg, nl = self.net.pair_columns(h[io], h[ig])
        else:
            o, g, t, dep = self.batch(banks)
            fo, fg, ldo, ldg, nl = self.net.pair(o, g)
            ld, true_depth = torch.cat([ldo, ldg]), torch.cat([dep[:, 0], dep[:, 1]])
        logits = match_logits(self.net, fo, fg, nl)
        if LOSS == "joint":  # one softmax over the observation's columns and "not seen"
            ce = F.cross_entropy(logits.reshape(-1, COLS + 1), t.reshape(-1))
        else:  # "split": where among the columns (seen goal columns only) + seen or not (BCE)
            seen = t < NONE
            where = F.cross_entropy(logits[..., :COLS][seen], t[seen]) if seen.any() else 0.0
            ce = where + F.binary_cross_entropy_with_logits(logits[..., NONE], (~seen).float())
        true_ld = torch.log(true_depth.clamp(min=0.05))
        dl = F.l1_loss(ld, true_ld)
        loss = ce + dl
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.sched.step()
        return {"ce": ce.item(), "depth_l1": dl.item()}

    @torch.no_grad()
    def evaluate(self, held) -> dict:
        errs, gt_errs, ahead, used, bears, trues, shared, vis_all = ([] for _ in range(8))
        acc_seen, acc_twin, acc_none, dep_err = ([] for _ in range(4))
        for b, d in held:
            v, g = np.nonzero(b.category >= 0)
            t = match_targets(b, d, v, g, self.slopes, self.tan_half)
            gv = b.goals[g]
            imgs = torch.from_numpy(b.images)
            ld = self.net(imgs)[1]  # monocular depth of every view
            logits = []
            for i in range(0, len(v), 512):
                fo, fg, _, _, nl = self.net.pair(imgs[v[i : i + 512]], imgs[gv[i : i + 512]])
                logits.append(match_logits(self.net, fo, fg, nl))
            logits = torch.cat(logits)
            if LOSS == "joint":
                prob = logits.softmax(-1).numpy()  # [N,K,COLS+1]
            else:
                p_none = torch.sigmoid(logits[..., NONE:])
                prob = torch.cat(
                    [logits[..., :COLS].softmax(-1) * (1 - p_none), p_none], -1
                ).numpy()
            pred = prob.argmax(-1)
            seen = t < NONE
            where = prob[..., :COLS].argmax(-1)  # best observation column, "not seen" aside
            acc_seen.append((np.abs(where - t) <= 1)[seen])
            twin = np.broadcast_to((b.roles[v] == ROLES.index("twin"))[:, None], seen.shape)
            acc_twin.append((np.abs(where - t) <= 1)[seen & twin])
            acc_none.append((pred == NONE)[~seen])
            depth = ld.exp().numpy()
            dep_err.append(np.abs(depth - d).mean(1))
            # geometry: goal-frame points from the goal's predicted depth, observation-frame
            # points at the expected matched column with the observation's predicted depth
            pm = prob[..., :COLS] / np.maximum(prob[..., :COLS].sum(-1, keepdims=True), 1e-9)
            jexp = (pm * np.arange(COLS)).sum(-1)  # [N,K]
            jr = np.clip(np.rint(jexp).astype(int), 0, COLS - 1)
            slope_o = np.interp(jexp, np.arange(COLS), self.slopes)
            do = np.take_along_axis(depth[v], jr, axis=1)
            dg = depth[gv]
            q = np.stack([dg, dg * self.slopes[None]], -1)
            p = np.stack([do, do * slope_o], -1)
            conf = 1.0 - prob[..., NONE]
            w = np.where(conf > 0.5, conf, 0.0)
            bear, ok = procrustes_bearing(q, p, w)
            true = b.targets["bearing"][v, g]
            err = np.where(ok, wrap_deg(bear - true), np.abs(np.degrees(true)))
            # the same geometry with the simulator's matches and depths: the method's floor
            dgt = np.take_along_axis(d[v], np.minimum(t, COLS - 1), axis=1)
            pg = np.stack([dgt, dgt * self.slopes[np.minimum(t, COLS - 1)]], -1)
            qg = np.stack([d[gv], d[gv] * self.slopes[None]], -1)
            bg, okg = procrustes_bearing(qg, pg, seen.astype(float))
            gt_errs.append(np.where(okg, wrap_deg(bg - true), np.abs(np.degrees(true))))
            shared.append(okg)
            errs.append(err)
            bears.append(bear)
            trues.append(true)
            ahead.append(np.abs(np.degrees(true)))
            used.append(ok)
            vis_all.append(b.targets["visible"][v, g] > 0.5)
        cat = np.concatenate
        errs, gt_errs, ahead, used = cat(errs), cat(gt_errs), cat(ahead), cat(used)
        bears, trues, shared, vis = cat(bears), cat(trues), cat(shared), cat(vis_all)
        vs = vis & shared  # in view and sharing >= 2 columns with the goal view
        return {
            "pairs": len(errs),
            "visible_pairs": int(vis.sum()),
            "bearing_err_visible_deg": float(errs[vis].mean()),
            "bearing_err_visible_median_deg": float(np.median(errs[vis])),
            "ahead_err_visible_deg": float(ahead[vis].mean()),
            "gt_geometry_err_visible_deg": float(gt_errs[vis].mean()),
            "visible_with_matches": float(used[vis].mean()),
            "visible_sharing_pairs": int(vs.sum()),
            "bearing_err_visible_sharing_deg": float(errs[vs].mean()),
            "ahead_err_visible_sharing_deg": float(ahead[vs].mean()),
            "gt_geometry_err_visible_sharing_deg": float(gt_errs[vs].mean()),
            "ahead_err_visible_not_sharing_deg": float(ahead[vis & ~shared].mean()),
            "side_acc_visible": float(
                (np.sign(bears[vis]) == np.sign(trues[vis]))[used[vis]].mean()
            ),
            "beats_ahead_visible": float((errs[vis] < ahead[vis]).mean()),
            "where_acc_seen_pm1": float(cat(acc_seen).mean()),
            "where_acc_seen_twin_pm1": float(cat(acc_twin).mean()),
            "none_acc": float(cat(acc_none).mean()),
            "depth_abs_err_m": float(cat(dep_err).mean()),
        }


def _weights(path: str) -> dict:
    if not Path(path).is_file():
        raise IgnavError(f"no weights file {path} (a .pt this probe saved beside its OUT.jsonl)")
    return torch.load(path)


def _args() -> tuple[Path, int, int]:
    """OUT.jsonl, steps, eval_every from the command line; a run never overwrites an earlier one."""
    if len(sys.argv) < 2 or len(sys.argv) > 4:
        raise IgnavError("usage: colmatch_probe.py OUT.jsonl [steps] [eval_every] | eval W.pt")
    out = Path(sys.argv[1])
    try:
        steps, every = (int(a) for a in (sys.argv[2:] + ["3000", "500"][len(sys.argv) - 2 :]))
    except ValueError:
        raise IgnavError(f"steps and eval_every must be integers, got {sys.argv[2:]}") from None
    if steps < 1 or every < 1:
        raise IgnavError(f"steps and eval_every must be >= 1, got {steps}, {every}")
    if out.exists() or out.with_suffix(".pt").exists():
        raise IgnavError(f"{out} (or its .pt) exists: name another OUT, or remove it first")
    return out, steps, every


def main() -> None:
    if sys.argv[1:2] == ["eval"]:  # eval WEIGHTS.pt: the held-out figures of saved weights
        if len(sys.argv) != 3:
            raise IgnavError("usage: colmatch_probe.py eval W.pt")
        pr = Probe(100)
        pr.net.load_state_dict(_weights(sys.argv[2]))
        print(json.dumps(pr.evaluate([pr.bank(s, 12345) for s in pr.eval_seeds])))
        return
    out, steps, every = _args()
    torch.set_num_threads(1)
    pr = Probe(steps)
    if os.environ.get("COLMATCH_INIT"):  # continue from saved weights (fresh optimiser, schedule)
        pr.net.load_state_dict(_weights(os.environ["COLMATCH_INIT"]))
    t0 = time.time()
    held = [pr.bank(s, 12345) for s in pr.eval_seeds]
    rng = np.random.default_rng(int(os.environ.get("COLMATCH_SCENES", 1)))  # the scene draw
    seeds = iter(rng.integers(pr.lo, pr.hi, size=10**6))
    banks = [pr.train_bank(int(next(seeds)), 0) for _ in range(8)]
    sim = time.time() - t0
    log = out.open("w")
    run = {"ce": [], "depth_l1": []}
    for step in range(1, steps + 1):
        if step % 5 == 0:  # one fresh bank every 5 steps (8 slots), as the fresh-bank recipe
            t = time.time()
            banks[(step // 5) % 8] = pr.train_bank(int(next(seeds)), step)
            sim += time.time() - t
        for k, val in pr.step(banks).items():
            run[k].append(val)
        if step % every == 0 or step == steps:
            row = {"step": step, "wall_s": round(time.time() - t0, 1), "sim_s": round(sim, 1)}
            row |= {k: float(np.mean(val)) for k, val in run.items()}
            run = {k: [] for k in run}
            row |= pr.evaluate(held)
            print(json.dumps(row), flush=True)
            log.write(json.dumps(row) + "\n")
            log.flush()
            with atomic_file(out.with_suffix(".pt")) as tmp:  # never a half-written .pt
                torch.save(pr.net.state_dict(), tmp)


if __name__ == "__main__":
    with exit_on_error():
        main()
