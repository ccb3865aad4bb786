"""Prototype (see README.md): the fused CNN fine-tuned from the shipped weights to say (out of view | in view
in bearing bin 1..3). Usage: python fused_detector.py TRAIN.zarr VAL.zarr [STRIDE] [SECONDS]"""

import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from data import bin_labels, frame_labels

from ignav.data.store import TrajectoryStore
from ignav.models.fused_cnn import FusedCNNEncoder


def main() -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    BINS, STRIDE = 3, int(sys.argv[3]) if len(sys.argv) > 3 else 2

    def small(x):  # uint8 [n,128,128,3] -> uint8 [n,64,64,3] (2x2 mean)
        return x.reshape(len(x), 64, 2, 64, 2, 3).mean((2, 4)).astype(np.uint8)

    def load(path, stride):
        st = TrajectoryStore.open(path)
        seen, ep, b = frame_labels(st)
        keep = np.arange(0, st.num_frames, stride)
        imgs = np.concatenate(
            [
                small(st.read_frames("rgb", lo, min(lo + 4096, st.num_frames)))[::1]
                for lo in range(0, st.num_frames, 4096)
            ]
        )[keep]
        goals = small(st.read_goals("rgb", slice(None)))
        y = bin_labels(seen, b, BINS)[keep]
        return (
            torch.from_numpy(imgs),
            torch.from_numpy(goals),
            torch.from_numpy(ep[keep]),
            torch.from_numpy(y),
        )

    t0 = time.time()
    tr = load(sys.argv[1], STRIDE)
    va = load(sys.argv[2], 1)
    print(
        f"loaded {len(tr[0])} train, {len(va[0])} val frames in {time.time() - t0:.0f}s; val in-view share {(va[3] > 0).float().mean():.3f}",
        flush=True,
    )
    enc = FusedCNNEncoder(
        name="det",
        image_size=64,
        pretrained=True,
        weights="ignav:encoders/fused_cnn_gridhouse",
        trainable=True,
    )
    head = torch.nn.Linear(enc.out_dim, BINS + 1)
    params = list(enc.parameters()) + list(head.parameters())
    opt = torch.optim.AdamW(params, 5e-4, weight_decay=1e-4)

    def evaluate(data, n=None):
        enc.eval()
        preds = []
        with torch.no_grad():
            for i in range(0, len(data[0]) if n is None else n, 512):
                x, g = data[0][i : i + 512], data[1][data[2][i : i + 512]]
                preds.append(head(enc.features(x, g)).argmax(1))
        enc.train()
        p = torch.cat(preds).numpy()
        y = data[3][: len(p)].numpy()
        det, true = p > 0, y > 0
        both = det & true
        return dict(
            acc=np.mean(p == y),
            precision=(both).sum() / max(det.sum(), 1),
            recall=both.sum() / max(true.sum(), 1),
            false_alarm=(det & ~true).sum() / max((~true).sum(), 1),
            bin_acc=(p[both] == y[both]).mean() if both.any() else 0,
        )

    step, B, budget = 0, 64, float(sys.argv[4]) if len(sys.argv) > 4 else 900
    t0 = time.time()
    while time.time() - t0 < budget:
        perm = torch.randperm(len(tr[0]))
        for i in range(0, len(perm) - B, B):
            j = perm[i : i + B]
            x, g, y = tr[0][j], tr[1][tr[2][j]], tr[3][j]
            if torch.rand(()) < 0.5:  # mirror both images: left and right bins swap
                x, g = x.flip(2), g.flip(2)
                y = torch.where(y > 0, BINS + 1 - y, y)
            loss = F.cross_entropy(head(enc.features(x, g)), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            if step % 500 == 0:
                m = evaluate(va, 4096)
                print(
                    f"step {step} {time.time() - t0:.0f}s loss {loss.item():.3f} val4k "
                    + " ".join(f"{k} {v:.3f}" for k, v in m.items()),
                    flush=True,
                )
            if time.time() - t0 > budget:
                break
    m = evaluate(va)
    print("final val " + " ".join(f"{k} {v:.3f}" for k, v in m.items()), flush=True)
    torch.save({"enc": enc.state_dict(), "head": head.state_dict()}, "fused_detector.pt")


if __name__ == "__main__":
    main()
