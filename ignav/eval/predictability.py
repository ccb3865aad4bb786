"""Label predictability: how well a fitted policy reproduces its own training labels, split by
whether the goal was in view at that step (the simulator's `in_view`) and by path type.

A policy that imitates a privileged expert can only reproduce the labels its inputs determine: where
the goal is out of view, the oracle's turn depends on the map it reads. So the split says where the
imitation gap sits. One table per (expert, policy):

    rows = label_predictability(module, datamodule, split="train")
    print(predictability_markdown(rows, "oracle labels"))

Pieces: `goal_in_view_frames` (per stored frame, from its pose and its episode's goal),
`window_predictions` (the policy's argmax action per frame, from non-overlapping windows as in
offline evaluation), `predictability` (the table from plain arrays).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ignav.task import PATH_TYPES


def goal_in_view_frames(store, view_range: float = math.inf, hfov_deg: float | None = None):
    """bool [num_frames]: the episode's goal position was in view (FOV, no wall, within range)."""
    from ignav.sim.env import load_scene
    from ignav.sim.scenes import scene_config
    from ignav.sim.visibility import in_view

    sim = store.attrs.get("sim", {}) or {}
    hfov = float(hfov_deg if hfov_deg is not None else sim.get("hfov_deg", 90.0))
    scene_cfg = scene_config(sim)
    ep = store.episodes
    goals = store.read_goals("position", slice(None))
    pos = store.read_frames("position", 0, store.num_frames)
    heading = store.read_frames("heading", 0, store.num_frames)
    out = np.zeros(store.num_frames, bool)
    for e in range(store.num_episodes):
        scene, _ = load_scene(str(ep["scene_id"][e]), scene_cfg)
        gx, gy = float(goals[e][0]), float(goals[e][1])
        s = int(ep["frame_start"][e])
        for f in range(s, s + int(ep["num_steps"][e])):
            out[f] = in_view(
                scene,
                float(pos[f, 0]),
                float(pos[f, 1]),
                float(heading[f]),
                gx,
                gy,
                hfov,
                view_range,
            )
    return out


def window_predictions(predict: Callable, dataset, batch_size: int = 64) -> np.ndarray:
    """int64 [num store frames]: `predict(batch)` logits' argmax per frame, -1 where not covered.

    `dataset` is a `WindowDataset`; windows are the non-overlapping ones (starts 0, T, 2T, ...).
    """
    import torch

    from ignav.data.windows import sequential_windows

    keys = sequential_windows(dataset.num_steps.numpy(), dataset.T)
    out = np.full(int(dataset.labels.shape[0]), -1, np.int64)
    with torch.no_grad():
        for i in range(0, len(keys), batch_size):
            batch = dataset.__getitems__([tuple(k) for k in keys[i : i + batch_size].tolist()])
            preds = predict(batch).argmax(dim=-1).cpu()  # [B, T]
            frame = (
                dataset.frame_start[batch["trajectory"]][:, None]
                + batch["start"][:, None]
                + torch.arange(dataset.T)
            )
            mask = batch["mask"]
            out[frame[mask].numpy()] = preds[mask].numpy()
    return out


def predictability(
    preds: np.ndarray, labels: np.ndarray, in_view: np.ndarray, path_type: np.ndarray
) -> list[dict]:
    """Accuracy rows {path_type, goal_in_view, steps, accuracy} over frames with preds >= 0.

    `path_type` per frame (names); rows for each path type and "all", each split into in view,
    out of view and "all".
    """
    preds, labels = np.asarray(preds), np.asarray(labels)
    in_view, path_type = np.asarray(in_view, bool), np.asarray(path_type)
    covered = preds >= 0
    rows = []
    for p in (*PATH_TYPES, "all"):
        sel_p = covered & ((path_type == p) if p != "all" else True)
        for name, sel_v in (("in view", in_view), ("out of view", ~in_view), ("all", True)):
            sel = sel_p & sel_v
            n = int(sel.sum())
            acc = float((preds[sel] == labels[sel]).mean()) if n else math.nan
            rows.append({"path_type": p, "goal_in_view": name, "steps": n, "accuracy": acc})
    return rows


def predictability_markdown(rows: list[dict], title: str = "Label predictability") -> str:
    """The rows of `predictability` as a markdown table."""
    lines = [
        f"### {title}",
        "",
        "| path type | goal | steps | accuracy |",
        "| --- | --- | ---: | ---: |",
    ]
    for r in rows:
        acc = "-" if math.isnan(r["accuracy"]) else f"{100 * r['accuracy']:.1f}%"
        lines.append(f"| {r['path_type']} | {r['goal_in_view']} | {r['steps']} | {acc} |")
    return "\n".join(lines) + "\n"


def label_predictability(
    module,
    datamodule,
    split: str = "train",
    view_range: float = math.inf,
    batch_size: int = 64,
) -> list[dict]:
    """`predictability` of a fitted GCBC module on a TrajectoryDataModule split's own labels."""
    from ignav.data.store import TrajectoryStore

    if split not in datamodule.datasets:
        datamodule.datasets[split] = datamodule._load(split)
    ds = datamodule.datasets[split]
    store = TrajectoryStore.open(datamodule.store_path(split))
    view = goal_in_view_frames(store, view_range)
    names = np.asarray(PATH_TYPES)
    frame_pt = np.full(store.num_frames, "", dtype=object)
    for s, n, p in zip(ds.frame_start.tolist(), ds.num_steps.tolist(), ds.path_type.tolist()):
        frame_pt[s : s + n] = names[p]
    was_training = getattr(module, "training", False)
    if hasattr(module, "eval"):
        module.eval()
    try:
        preds = window_predictions(module, ds, batch_size)
    finally:
        if was_training:
            module.train()
    return predictability(preds, ds.labels.numpy(), view, frame_pt)
