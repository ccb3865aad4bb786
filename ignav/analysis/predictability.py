"""Label predictability: how well a fitted policy reproduces its own training labels, split by
whether the goal was in view at that step (the simulator's `in_view`) and by path type.

A policy that imitates a privileged expert can only reproduce the labels its inputs determine: where
the goal is out of view, the oracle's turn depends on the map it reads. So the split says where the
imitation gap sits. One table per (expert, policy):

    rows = label_predictability(module, datamodule, split="train")
    print(predictability_markdown(rows, "oracle labels"))

From the command line, for checkpoints of `python -m ignav.train` (each on its own run's data unless
`--data-dir` says otherwise; `checkpoint_predictability` is the same from Python):

    python -m ignav.analysis.predictability RUN_DIR [RUN_DIR ...] [--split train] [--out table.md]

Pieces: `goal_in_view_frames` (per stored frame, from its pose and its episode's goal; it lives in
`ignav.data.goal_view`, which the DataModule also reads),
`window_predictions` (the policy's argmax action per frame, from non-overlapping windows as in
offline evaluation; in `ignav.eval.predictions`, which the DAgger loop also reads),
`predictability` (the table from plain arrays).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ignav.data.goal_view import goal_in_view_frames
from ignav.errors import IgnavError, exit_on_error
from ignav.eval.predictions import split_predictions
from ignav.task import PATH_TYPES, SPLITS


def predictability(
    preds: np.ndarray, labels: np.ndarray, in_view: np.ndarray, path_type: np.ndarray
) -> list[dict]:
    """Accuracy rows {path_type, goal_in_view, steps, accuracy, mode} over frames with preds >= 0.

    `mode` is the share of the cell's most frequent label (what a constant predictor scores there).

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
            # The constant predictor of this cell: the share of its most frequent label.
            mode = float(np.bincount(labels[sel]).max() / n) if n else math.nan
            rows.append(
                {"path_type": p, "goal_in_view": name, "steps": n, "accuracy": acc, "mode": mode}
            )
    return rows


def predictability_markdown(rows: list[dict], title: str = "Label predictability") -> str:
    """The rows of `predictability` as a markdown table."""
    lines = [
        f"### {title}",
        "",
        "| path type | goal | steps | accuracy | most frequent label |",
        "| --- | --- | ---: | ---: | ---: |",
    ]

    def pct(v) -> str:
        return "-" if v is None or math.isnan(v) else f"{100 * v:.1f}%"

    for r in rows:
        acc, mode = pct(r["accuracy"]), pct(r.get("mode"))
        lines.append(f"| {r['path_type']} | {r['goal_in_view']} | {r['steps']} | {acc} | {mode} |")
    return "\n".join(lines) + "\n"


def label_predictability(
    module,
    datamodule,
    split: str = "train",
    view_range: float = math.inf,
    batch_size: int = 64,
) -> list[dict]:
    """`predictability` of a fitted GCBC module on a TrajectoryDataModule split's own labels."""
    ds, store, preds = split_predictions(module, datamodule, split, batch_size)
    view = goal_in_view_frames(store, view_range)
    names = np.asarray(PATH_TYPES)
    frame_pt = np.full(store.num_frames, "", dtype=object)
    for s, n, p in zip(ds.frame_start.tolist(), ds.num_steps.tolist(), ds.path_type.tolist()):
        frame_pt[s : s + n] = names[p]
    return predictability(preds, ds.labels.numpy(), view, frame_pt)


def run_data_dir(ckpt: Path) -> Path:
    """The dataset folder a checkpoint was trained on (its run's config.yaml), or IgnavError."""
    from omegaconf import OmegaConf

    saved = Path(ckpt).parent.parent / "config.yaml"
    if not saved.is_file():
        raise IgnavError(
            f"{ckpt}: no run config.yaml beside its checkpoints folder to say which data it was "
            "trained on; pass --data-dir <dataset folder>"
        )
    data_dir = OmegaConf.select(OmegaConf.load(saved), "datamodule.dir")
    if not data_dir:
        raise IgnavError(f"{saved} names no datamodule.dir; pass --data-dir <dataset folder>")
    return Path(str(data_dir))


def checkpoint_predictability(
    ckpt_path,
    data_dir=None,
    split: str = "train",
    view_range: float = math.inf,
    batch_size: int = 64,
) -> tuple[Path, Path, list[dict]]:
    """(resolved .ckpt, data folder, `label_predictability` rows) of a checkpoint or run dir.

    The datamodule is built from the checkpoint itself (encoder key, T, per-step inputs); the data
    folder is `data_dir`, else the one the run was trained on.
    """
    from ignav.eval.checkpoints import load_checkpoint, module_datamodule

    if split not in SPLITS:
        raise IgnavError(f"split={split!r}: choose one of {list(SPLITS)}")
    path, module = load_checkpoint(ckpt_path, "cpu")
    folder = Path(data_dir) if data_dir else run_data_dir(path)
    if not (folder / f"{split}.zarr").exists():
        raise IgnavError(f"{folder / f'{split}.zarr'} does not exist (--data-dir, --split)")
    dm = module_datamodule(module, folder)
    return path, folder, label_predictability(module, dm, split, view_range, batch_size)


def main(argv: list[str] | None = None) -> int:
    """`python -m ignav.analysis.predictability`: each checkpoint's accuracy on its own labels."""
    p = argparse.ArgumentParser(
        prog="python -m ignav.analysis.predictability", description=main.__doc__
    )
    p.add_argument("ckpts", nargs="+", help="run directories or .ckpt files of `ignav.train`")
    p.add_argument("--data-dir", default=None, help="dataset folder (default: each run's own)")
    p.add_argument("--split", default="train", help="train | val | test (default train)")
    p.add_argument(
        "--view-range", type=float, default=math.inf, help="goal in view within this (m; inf)"
    )
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--out", default=None, help="also write the tables to this Markdown file")
    args = p.parse_args(argv)
    with exit_on_error():
        tables = []
        for ckpt in args.ckpts:
            path, folder, rows = checkpoint_predictability(
                ckpt, args.data_dir, args.split, args.view_range, args.batch_size
            )
            title = f"{folder.name} {args.split} labels, {path.parent.parent.name}/{path.name}"
            tables.append(predictability_markdown(rows, title))
            print(tables[-1], flush=True)
        if args.out:
            from ignav.io import atomic_file

            with atomic_file(args.out) as tmp:
                tmp.write_text("\n".join(tables))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
