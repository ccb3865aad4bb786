"""A fitted policy's argmax action per stored frame of a split, from non-overlapping windows as in
offline evaluation (what `ignav.analysis.predictability`, `ignav.analysis.turn_split` and the DAgger
loop's offline accuracy read)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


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


def split_predictions(module, datamodule, split: str, batch_size: int = 64):
    """(WindowDataset, TrajectoryStore, argmax per frame [num frames]) of a fitted module on a
    TrajectoryDataModule split, predicted in eval mode (the module's mode is restored)."""
    from ignav.data.store import TrajectoryStore

    ds = datamodule.dataset(split)
    store = TrajectoryStore.open(datamodule.store_path(split))
    was_training = getattr(module, "training", False)
    if hasattr(module, "eval"):
        module.eval()
    try:
        preds = window_predictions(module, ds, batch_size)
    finally:
        if was_training:
            module.train()
    return ds, store, preds
