"""Fit a goal-in-view probe (ignav.models.in_view) on a dataset's cached frozen-encoder features.

    python -m ignav.analysis.in_view_probe <data dir> --out <probe dir> [--key KEY] [--epochs 15]
        [--input goal_in_view | goal_overlap]

It reads `<data dir>/train.zarr` and `val.zarr`, each frame's cached features and its episode
goal's, and labels every frame with whether its goal was in view (ignav.data.goal_view), or with
`--input goal_overlap` whether its goal image's content was (the `goal_overlap` bit). It trains
on train and keeps the epoch with the best F1 of "in view" on val (the choice is made on val only).
The probe directory gets the weights and a manifest with the val figures (precision, recall, the
false-alarm rate on out-of-view frames) and this command; `eval.in_view_probe=<probe dir>` then
gives a `model.inputs=[goal_in_view]` (or `[goal_overlap]`) policy its bit from the camera at
rollout.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ignav.data.features_cache import feature_keys, load_features
from ignav.data.goal_view import goal_in_view_frames, goal_overlap_frames
from ignav.data.store import TrajectoryStore
from ignav.errors import IgnavError, exit_on_error
from ignav.io import atomic_dir
from ignav.models.in_view import PROBE_INPUTS, InViewProbe, save_probe
from ignav.sim.visibility import overlap_seen


def split_data(
    store: TrajectoryStore, key: str, bit: str = "goal_in_view"
) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """(frame features [N,D], their goals' features [N,D], the bits [N] of input `bit`) of one
    store: whether each frame's goal was in view, or (goal_overlap) its goal image's content."""
    frames, goals = load_features(store, key)
    episode = store.read_frames("episode_index", 0, store.num_frames)
    x = torch.from_numpy(frames.astype(np.float32))
    g = torch.from_numpy(goals.astype(np.float32))[torch.from_numpy(episode.astype(np.int64))]
    if bit == "goal_overlap":
        return x, g, overlap_seen(goal_overlap_frames(store))
    return x, g, goal_in_view_frames(store)


def detection_figures(said: np.ndarray, seen: np.ndarray) -> dict[str, float]:
    """Precision, recall, F1, false-alarm rate (on the out-of-view frames) and accuracy."""
    said, seen = np.asarray(said, bool), np.asarray(seen, bool)
    hits = float((said & seen).sum())
    precision = hits / max(int(said.sum()), 1)
    recall = hits / max(int(seen.sum()), 1)
    return {
        "precision": precision,
        "recall": recall,
        "f1": 2 * precision * recall / max(precision + recall, 1e-12),
        "false_alarm": float((said & ~seen).sum()) / max(int((~seen).sum()), 1),
        "accuracy": float((said == seen).mean()) if len(seen) else 0.0,
    }


def _pick_key(stores: list[TrajectoryStore], key: str | None) -> str:
    common = set(feature_keys(stores[0])) & set(feature_keys(stores[1]))
    if key:
        if key not in common:
            raise IgnavError(
                f"--key {key!r} is not cached in both train and val (cached in both: "
                f"{sorted(common) or 'none'}); build it with `python -m ignav.features`"
            )
        return key
    if len(common) != 1:
        raise IgnavError(
            f"train and val share {len(common)} cached feature keys ({sorted(common) or 'none'}); "
            "name one with --key"
        )
    return common.pop()


def fit_probe(
    train: tuple,
    val: tuple,
    epochs: int = 15,
    hidden: int = 256,
    seed: int = 0,
    batch_size: int = 256,
    lr: float = 1e-3,
    progress: bool = False,
) -> tuple[InViewProbe, dict, list[dict]]:
    """(probe, the val figures of the epoch kept, every epoch's) fitted on train = (frame
    features [N,D], goal features [N,D], bits [N]), keeping the epoch of the best F1 on val."""
    xt, gt, yt = train
    xv, gv, yv = val
    torch.manual_seed(seed)
    probe = InViewProbe(xt.shape[1], hidden)
    probe.set_normalisation(torch.cat([xt, gt], dim=1))
    opt = torch.optim.AdamW(probe.parameters(), lr=lr, weight_decay=1e-2)
    target = torch.from_numpy(yt.astype(np.float32))
    gen = torch.Generator().manual_seed(seed)
    best, best_state, history = None, None, []
    for epoch in tqdm(range(epochs), desc="in-view probe", disable=not progress):
        probe.train()
        for idx in torch.randperm(len(xt), generator=gen).split(batch_size):
            loss = torch.nn.functional.binary_cross_entropy_with_logits(
                probe(xt[idx], gt[idx]), target[idx]
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
        probe.eval()
        figures = detection_figures(probe.in_view(xv, gv).numpy(), yv)
        history.append({"epoch": epoch + 1, **figures})
        if best is None or figures["f1"] > best["f1"]:
            best = history[-1]
            best_state = {k: v.clone() for k, v in probe.state_dict().items()}
    probe.load_state_dict(best_state)
    return probe, best, history


def fit(
    data_dir: Path,
    out: Path,
    key: str | None = None,
    epochs: int = 15,
    hidden: int = 256,
    seed: int = 0,
    batch_size: int = 256,
    lr: float = 1e-3,
    progress: bool = True,
    command: str = "",
    bit: str = "goal_in_view",
) -> dict:
    """Fit, choose the epoch on val, write the probe directory; returns its manifest."""
    if epochs < 1 or hidden < 1 or batch_size < 1 or lr <= 0:
        raise IgnavError("--epochs, --hidden and --batch-size must be >= 1 and --lr > 0")
    if bit not in PROBE_INPUTS:
        raise IgnavError(f"--input {bit}: choose one of {', '.join(PROBE_INPUTS)}")
    paths = [data_dir / f"{split}.zarr" for split in ("train", "val")]
    for p in paths:
        if not p.exists():
            raise IgnavError(f"no store {p}; collect it with `python -m ignav.collect`")
    stores = [TrajectoryStore.open(p) for p in paths]
    key = _pick_key(stores, key)
    (xt, gt, yt), (xv, gv, yv) = (split_data(s, key, bit) for s in stores)
    probe, best, history = fit_probe(
        (xt, gt, yt), (xv, gv, yv), epochs, hidden, seed, batch_size, lr, progress
    )
    manifest = {
        "encoder_key": key,
        "input": bit,
        "data_dir": str(data_dir),
        "train_frames": len(xt),
        "val_frames": len(xv),
        "in_view_share": {"train": float(yt.mean()), "val": float(yv.mean())},
        "chosen_on_val": best,
        "history": history,
        "epochs": epochs,
        "seed": seed,
        "command": command,
    }
    with atomic_dir(out) as tmp:
        save_probe(probe, tmp, manifest)
    return manifest


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m ignav.analysis.in_view_probe", description=__doc__
    )
    parser.add_argument(
        "data_dir", type=Path, help="a dataset directory with train.zarr and val.zarr"
    )
    parser.add_argument("--out", type=Path, required=True, help="the probe directory to write")
    parser.add_argument(
        "--key", help="the cached feature key (default: the one train and val share)"
    )
    parser.add_argument("--epochs", type=int, default=15)
    parser.add_argument("--hidden", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument(
        "--input", default="goal_in_view", help="the bit to give: goal_in_view | goal_overlap"
    )
    args = parser.parse_args(argv)
    command = shlex.join(["python", "-m", "ignav.analysis.in_view_probe", *(argv or sys.argv[1:])])
    with exit_on_error():
        m = fit(args.data_dir, args.out, args.key, args.epochs, args.hidden, args.seed,
                args.batch_size, args.lr, command=command, bit=args.input)  # fmt: skip
        b = m["chosen_on_val"]
        print(
            f"{m['input']} probe -> {args.out} (epoch {b['epoch']}, val: precision "
            f"{b['precision']:.3f} recall {b['recall']:.3f} false alarms {b['false_alarm']:.3f} "
            f"on {m['val_frames']} frames, {100 * m['in_view_share']['val']:.1f}% with the bit)"
        )


if __name__ == "__main__":
    main()
