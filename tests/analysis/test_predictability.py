"""Label predictability: accuracy by goal-in-view and path type, window coverage, in-view flags,
the command over a trained run, its bad input."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from ignav.analysis.predictability import (
    checkpoint_predictability,
    label_predictability,
    main,
    predictability,
    predictability_markdown,
)
from ignav.data.datamodule import TrajectoryDataModule
from ignav.data.goal_view import goal_in_view_frames
from ignav.data.store import TrajectoryStore, TrajectoryStoreWriter
from ignav.data.windows import WindowDataset
from ignav.eval.checkpoints import load_checkpoint, resolve_checkpoint
from ignav.eval.predictions import window_predictions
from ignav.sim.env import load_scene
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import SceneConfig
from ignav.sim.visibility import in_view

CONF = str(Path(__file__).parents[2] / "conf")
SMALL = {"min_size": 6.0, "max_size": 7.0, "max_rooms": 3}


def _row(rows, p, v):
    return next(r for r in rows if r["path_type"] == p and r["goal_in_view"] == v)


def test_accuracy_is_split_by_view_and_path_type():
    labels = np.array([1, 1, 2, 3, 0, 1, 2, 2])
    preds = np.array([1, 0, 2, 3, 0, 2, -1, -1])  # the last two frames are not covered
    view = np.array([1, 1, 0, 0, 1, 0, 1, 0], bool)
    pt = np.array(["straight"] * 4 + ["curved"] * 4)
    rows = predictability(preds, labels, view, pt)
    assert _row(rows, "straight", "in view") == {
        "path_type": "straight", "goal_in_view": "in view", "steps": 2, "accuracy": 0.5,
        "mode": 1.0,
    }  # fmt: skip
    assert _row(rows, "straight", "out of view")["accuracy"] == 1.0
    assert _row(rows, "curved", "in view")["accuracy"] == 1.0
    assert _row(rows, "curved", "out of view")["accuracy"] == 0.0
    assert _row(rows, "all", "all") == {
        "path_type": "all", "goal_in_view": "all", "steps": 6, "accuracy": 4 / 6, "mode": 0.5,
    }  # fmt: skip
    assert _row(rows, "curved", "all")["mode"] == 0.5  # labels 0, 1 (2, 2 are not covered)
    md = predictability_markdown(rows, "t")
    assert "| curved | out of view | 1 | 0.0% | 100.0% |" in md


def _dataset(num_steps=(5, 3, 9), T=4, select=(0, 2)):
    n = int(sum(num_steps))
    labels = torch.arange(n) % 4
    start = np.concatenate([[0], np.cumsum(num_steps)[:-1]])
    sel = np.array(select)
    episodes = {
        "frame_start": start[sel],
        "num_steps": np.array(num_steps)[sel],
        "path_type": np.array([0, 1])[: len(sel)],
        "difficulty": np.zeros(len(sel), int),
    }
    frames = torch.zeros(n, 3)
    return WindowDataset(frames, torch.zeros(3, 3), labels, labels, episodes, sel, T)


def test_window_predictions_cover_exactly_the_selected_frames():
    ds = _dataset()
    perfect = window_predictions(lambda b: torch.nn.functional.one_hot(b["target"], 4).float(), ds)
    covered = np.r_[0:5, 8:17]
    assert (perfect[covered] == ds.labels.numpy()[covered]).all()
    assert (np.delete(perfect, covered) == -1).all()
    forward = window_predictions(
        lambda b: torch.tensor([0.0, 1, 0, 0]).expand(*b["mask"].shape, 4), ds, 1
    )
    assert (forward[covered] == 1).all()


def _write_store(path, scene_id):
    scene, _ = load_scene(scene_id, SceneConfig(**SMALL))
    nav = NavGrid(scene)
    free = np.argwhere(nav.free)
    rng = np.random.default_rng(0)
    picks = free[rng.choice(len(free), 22, replace=False)]
    xy = (picks[:, ::-1] + 0.5) * nav.cell  # (x, y)
    E, steps = 2, 10
    goal = xy[:E]
    pos = xy[E : E + E * steps]
    # Even frames face their goal (to the nearest 30 degrees), odd frames face away from it.
    g = np.repeat(goal, steps, axis=0)
    k = np.round(np.arctan2(g[:, 1] - pos[:, 1], g[:, 0] - pos[:, 0]) / (math.pi / 6)).astype(int)
    heading = ((k + 6 * (np.arange(E * steps) % 2)) % 12) * math.pi / 6
    episodes = {
        "episode_id": np.array(["a", "b"]), "scene_id": np.array([scene_id] * E),
        "path_type": np.array(["straight", "curved"]), "difficulty": np.array(["easy"] * E),
        "geodesic_distance": np.ones(E), "euclidean_distance": np.ones(E),
        "num_steps": np.full(E, steps), "expert_success": np.ones(E, bool),
        "expert_spl": np.ones(E), "expert_path_length": np.ones(E),
        "start_position": pos[::steps], "start_heading": heading[::steps],
    }  # fmt: skip
    frames = {
        "rgb": np.zeros((E * steps, 8, 8, 3), np.uint8), "action": np.arange(E * steps) % 4,
        "expert_action": np.arange(E * steps) % 4, "position": pos, "heading": heading,
        "collided": np.zeros(E * steps, bool), "reward": np.zeros(E * steps),
    }  # fmt: skip
    goals = {"rgb": np.zeros((E, 8, 8, 3), np.uint8), "position": goal, "heading": np.zeros(E)}
    w = TrajectoryStoreWriter(path, 8, {"sim": {"hfov_deg": 90.0, "scene": SMALL}})
    w.append(episodes, frames, goals)
    w.finalize()
    return scene, pos, heading, goal, steps


def test_goal_in_view_frames_and_the_whole_table(tmp_path):
    scene, pos, heading, goal, steps = _write_store(tmp_path / "train.zarr", "gridhouse/3")
    store = TrajectoryStore.open(tmp_path / "train.zarr")
    view = goal_in_view_frames(store)
    expect = [
        in_view(
            scene,
            *pos[f].astype(np.float32),
            np.float32(heading[f]),
            *goal[f // steps].astype(np.float32),
        )
        for f in range(len(pos))
    ]
    assert view.tolist() == expect
    assert view.sum() >= 2 and not view[1::2].any()  # some goals are in view; never from behind
    near = goal_in_view_frames(store, view_range=0.5)
    assert not (near & ~view).any() and near.sum() <= view.sum()
    # The glue: a datamodule-like object and a "policy" right exactly where the goal is in view.
    labels = torch.as_tensor(np.arange(len(pos)) % 4)
    episodes = {
        "frame_start": np.array([0, steps]), "num_steps": np.array([steps, steps]),
        "path_type": np.array([0, 1]), "difficulty": np.array([0, 0]),
    }  # fmt: skip
    ds = WindowDataset(
        torch.zeros(len(pos), 2), torch.zeros(2, 2), labels, labels, episodes, np.arange(2), 4
    )
    flags = torch.as_tensor(view)

    def policy(batch):
        frame = (
            ds.frame_start[batch["trajectory"]][:, None] + batch["start"][:, None] + torch.arange(4)
        )
        frame = frame.clamp_max(len(pos) - 1)
        wrong = (batch["target"] + 1) % 4
        return torch.nn.functional.one_hot(
            torch.where(flags[frame], batch["target"], wrong), 4
        ).float()

    dm = SimpleNamespace(
        dataset={"train": ds}.__getitem__, store_path=lambda split: tmp_path / f"{split}.zarr"
    )
    rows = label_predictability(policy, dm, "train")
    assert _row(rows, "all", "all")["steps"] == len(pos)
    assert _row(rows, "all", "in view")["accuracy"] == 1.0
    assert _row(rows, "all", "out of view")["accuracy"] == 0.0
    assert _row(rows, "straight", "all")["steps"] == steps


@pytest.fixture(scope="module")
def smoke_run(tiny_data_dir, tmp_path_factory):
    """A one-epoch smoke policy (T = 4) trained on the smoke store: its run directory."""
    from ignav.training import run

    out = tmp_path_factory.mktemp("predictability_run")
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                "+experiment=smoke", "logger=none", f"data.dir={tiny_data_dir}",
                "build_data=false", "test=false", "trainer.max_epochs=1",
                "datamodule.context_length=4",
            ],
        )  # fmt: skip
    cfg.paths.output_dir = str(
        out / "run"
    )  # no global HydraConfig (it would leak into later tests)
    run(cfg)
    return out / "run"


def test_the_command_tables_a_run_on_its_own_training_labels(
    smoke_run, tiny_data_dir, tmp_path, capsys
):
    out = tmp_path / "tables.md"
    assert main([str(smoke_run), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    md = out.read_text()
    assert md.strip() == printed.strip()
    # The same numbers by hand: the checkpoint's own T and encoder key on the run's data folder.
    _, module = load_checkpoint(smoke_run)
    assert int(module.context_length) == 4
    dm = TrajectoryDataModule(str(tiny_data_dir), module.encoder.key, context_length=4)
    ds = dm._load("train")
    preds = window_predictions(module, ds)
    acc = float((preds == ds.labels.numpy()).mean())
    total = f"| all | all | {ds.labels.shape[0]} | {100 * acc:.1f}% |"
    assert total in md
    assert f"### {tiny_data_dir.name} train labels, run/" in md
    path, folder, rows = checkpoint_predictability(smoke_run, split="val")
    assert folder == tiny_data_dir and path.suffix == ".ckpt"
    assert _row(rows, "all", "all")["steps"] == dm._load("val").labels.shape[0]
    views = [_row(rows, "all", v)["steps"] for v in ("in view", "out of view")]
    assert sum(views) == _row(rows, "all", "all")["steps"]


def _error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    return err[0]


def test_bad_input_is_one_error_line(smoke_run, tiny_data_dir, tmp_path, capsys):
    loose = tmp_path / "loose.ckpt"
    shutil.copy(resolve_checkpoint(smoke_run), loose)  # no run config.yaml beside it
    assert "pass --data-dir" in _error(capsys, [str(loose)])
    assert "val.zarr does not exist" in _error(
        capsys, [str(loose), "--data-dir", str(tmp_path), "--split", "val"]
    )
    assert "split='bogus'" in _error(capsys, [str(smoke_run), "--split", "bogus"])
    assert "does not exist" in _error(capsys, [str(tmp_path / "nothing")])
