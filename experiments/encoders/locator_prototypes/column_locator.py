"""Prototype 2: a column-attention goal locator (siamese CNN; per-column scores against the goal's
pooled descriptor; class 0 = out of view, 1..8 = the image column (11.25 deg each) holding the goal)."""

import math
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from data import load


def main() -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    COLS, H = 8, math.pi / 2
    tr = load(sys.argv[1], 2, "train_frames.npz")
    va = load(sys.argv[2], 1, "val_frames.npz")

    def label(seen, b):
        col = np.clip(np.floor((H / 2 - b) / (H / COLS)), 0, COLS - 1).astype(
            int
        )  # column 0: leftmost (+45 deg)
        return np.where(seen, 1 + col, 0)

    tr_y, va_y = torch.from_numpy(label(tr[3], tr[4])), torch.from_numpy(label(va[3], va[4]))
    tr_x, tr_g, tr_e = map(torch.from_numpy, tr[:3])
    va_x, va_g, va_e = map(torch.from_numpy, va[:3])
    print(f"train {len(tr_x)} val {len(va_x)} in view {va[3].mean():.3f}", flush=True)

    class ColLocator(nn.Module):
        def __init__(self, c=64):
            super().__init__()
            self.phi = nn.Sequential(
                nn.Conv2d(3, 32, 5, 2, 2),
                nn.ReLU(),
                nn.Conv2d(32, 64, 3, 2, 1),
                nn.ReLU(),
                nn.Conv2d(64, 64, 3, 2, 1),
                nn.ReLU(),
                nn.Conv2d(64, c, 3, 1, 1),
            )
            self.score = nn.Sequential(nn.Linear(3 * c, 128), nn.ReLU(), nn.Linear(128, 1))
            self.out = nn.Sequential(nn.Linear(3 * c, 128), nn.ReLU(), nn.Linear(128, 1))

        def embed(self, x):
            return self.phi(x.permute(0, 3, 1, 2).float() / 127.5 - 1.0)

        def forward(self, obs, goal):
            col = self.embed(obs).mean(2).transpose(1, 2)  # [B, 8, c]
            g = self.embed(goal).mean((2, 3))  # [B, c]
            ge = g[:, None].expand_as(col)
            s = self.score(torch.cat([col, ge, col * ge], -1)).squeeze(-1)  # [B, 8]
            o = self.out(torch.cat([col.mean(1), g, (col * ge).amax(1)], -1))  # [B, 1]
            return torch.cat([o, s], 1)

    net = ColLocator()
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-4)

    def bearing_of(cls):  # column centre
        return H / 2 - (cls - 1 + 0.5) * (H / COLS)

    def bin3(b):
        return np.clip(np.floor((b + H / 2) / (H / 3)), 0, 2)

    def evaluate(n=None):
        net.eval()
        preds = []
        with torch.no_grad():
            for i in range(0, len(va_x) if n is None else min(n, len(va_x)), 512):
                preds.append(net(va_x[i : i + 512], va_g[va_e[i : i + 512]]).argmax(1))
        net.train()
        p = torch.cat(preds).numpy()
        y = va_y[: len(p)].numpy()
        b = va[4][: len(p)]
        det, true = p > 0, y > 0
        both = det & true
        err = np.degrees(np.abs(bearing_of(p[both]) - b[both]))
        return dict(
            precision=both.sum() / max(det.sum(), 1),
            recall=both.sum() / max(true.sum(), 1),
            false_alarm=(det & ~true).sum() / max((~true).sum(), 1),
            bin3_acc=(bin3(bearing_of(p[both])) == bin3(b[both])).mean() if both.any() else 0,
            bearing_err_deg=err.mean() if both.any() else 0,
            ahead_err_deg=np.degrees(np.abs(b[true])).mean(),
        )

    step, B, budget, t0 = 0, 64, float(sys.argv[3]), time.time()
    while time.time() - t0 < budget:
        perm = torch.randperm(len(tr_x))
        for i in range(0, len(perm) - B, B):
            j = perm[i : i + B]
            x, g, y = tr_x[j], tr_g[tr_e[j]], tr_y[j]
            if torch.rand(()) < 0.5:  # mirror both: column c -> 7 - c
                x, g = x.flip(2), g.flip(2)
                y = torch.where(y > 0, COLS + 1 - y, y)
            loss = F.cross_entropy(net(x, g), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            if step % 1000 == 0:
                m = evaluate()
                print(
                    f"step {step} {time.time() - t0:.0f}s loss {loss.item():.3f} "
                    + " ".join(f"{k} {v:.3f}" for k, v in m.items()),
                    flush=True,
                )
            if time.time() - t0 > budget:
                break
    print("final " + " ".join(f"{k} {v:.3f}" for k, v in evaluate().items()), flush=True)
    torch.save(net.state_dict(), "column_locator.pt")


if __name__ == "__main__":
    main()
