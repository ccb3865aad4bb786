"""Prototype (see README.md): a linear and an MLP probe on the shipped fused encoder's cached features for
(out of view | in view in bearing bin 1..3). Usage: python frozen_feature_probe.py TRAIN.zarr VAL.zarr"""

import sys

import numpy as np
import torch

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from data import bin_labels, frame_labels

from ignav.data.features_cache import feature_keys, load_features
from ignav.data.store import TrajectoryStore


def main() -> None:
    torch.set_num_threads(1)

    def load(path):
        st = TrajectoryStore.open(path)
        key = next(k for k in feature_keys(st) if k.startswith("fused_cnn_gridhouse"))
        f, g = load_features(st, key)
        seen, ep, b = frame_labels(st)
        x = np.concatenate([f.astype(np.float32), g[ep].astype(np.float32)], 1)
        return x, seen, b, key

    xtr, str_, btr, key = load(sys.argv[1])
    xva, sva, bva, _ = load(sys.argv[2])
    print(key, xtr.shape, "in view share train", str_.mean(), "val", sva.mean())
    BINS = 3
    ytr, yva = bin_labels(str_, btr, BINS), bin_labels(sva, bva, BINS)
    Xtr, Xva = torch.tensor(xtr), torch.tensor(xva)
    mu, sd = Xtr.mean(0), Xtr.std(0) + 1e-6
    Xtr, Xva = (Xtr - mu) / sd, (Xva - mu) / sd
    for hidden in (0, 256):
        torch.manual_seed(0)
        d = Xtr.shape[1]
        net = (
            torch.nn.Linear(d, BINS + 1)
            if not hidden
            else torch.nn.Sequential(
                torch.nn.Linear(d, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, BINS + 1)
            )
        )
        opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-2)
        Y = torch.tensor(ytr)
        for _ in range(15):
            perm = torch.randperm(len(Y))
            for i in range(0, len(Y), 256):
                j = perm[i : i + 256]
                loss = torch.nn.functional.cross_entropy(net(Xtr[j]), Y[j])
                opt.zero_grad()
                loss.backward()
                opt.step()
        with torch.no_grad():
            pva = net(Xva).argmax(1).numpy()
            ptr = net(Xtr).argmax(1).numpy()

        def report(p, y, name):
            det, true = p > 0, y > 0
            prec = (det & true).sum() / max(det.sum(), 1)
            rec = (det & true).sum() / max(true.sum(), 1)
            both = det & true
            binacc = (p[both] == y[both]).mean() if both.any() else float("nan")
            fa = (det & ~true).sum() / max((~true).sum(), 1)
            print(
                f"  {name}: acc {np.mean(p == y):.3f} in-view precision {prec:.3f} recall {rec:.3f} false-alarm rate {fa:.3f} bin acc when both {binacc:.3f} (majority bin {np.bincount(y[true]).max() / true.sum():.3f})"
            )

        print("hidden", hidden)
        report(ptr, ytr, "train")
        report(pva, yva, "val")


if __name__ == "__main__":
    main()
