"""Evaluate set-up without the simulator: agent rows, episode sampling, bad checkpoints, pictures."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from eval_fixtures import make_fake_episodes, write_gibson_episodes
from omegaconf import OmegaConf

from ignav.errors import IgnavError
from ignav.eval.agents import agent_specs
from ignav.eval.checkpoints import load_learned_module, resolve_checkpoint
from ignav.eval.episodes import (
    load_eval_episodes,
    picture_sample,
    resolve_episodes_path,
    sample_per_category,
)
from ignav.eval.video import compose_frame, save_path_figure, write_video


def _cfg(**kw):
    base = {"agent": "learned", "ckpt_path": "runs/a", "label": None, "ckpts": {}, "baselines": []}
    return OmegaConf.create({**base, **kw})


def test_agent_rows():
    assert agent_specs(_cfg()) == [("ours", "learned", "runs/a")]
    assert agent_specs(_cfg(agent="expert")) == [("expert", "expert", None)]
    rows = agent_specs(_cfg(ckpts={"ours": "a", "BC-GRU": "b"}, baselines=["expert", "random"]))
    assert rows == [
        ("ours", "learned", "a"),
        ("BC-GRU", "learned", "b"),
        ("expert", "expert", None),
        ("random", "random", None),
    ]
    rows = agent_specs(_cfg(agent="random_no_stop", baselines=["random", "random_no_stop"]))
    assert rows == [("random_no_stop", "random_no_stop", None), ("random", "random", None)]
    with pytest.raises(IgnavError, match="agent must be"):
        agent_specs(_cfg(agent="oracle"))
    with pytest.raises(IgnavError, match="baselines"):
        agent_specs(_cfg(baselines=["human"]))


def test_sample_per_category_is_seeded_and_balanced():
    eps = make_fake_episodes(40)  # 4 categories x 10
    a = sample_per_category(eps, 3, seed=1)
    assert len(a) == 12
    counts = {}
    for e in a:
        counts[(e.path_type, e.difficulty)] = counts.get((e.path_type, e.difficulty), 0) + 1
    assert set(counts.values()) == {3}
    # Same seed, same sample whatever the file order; another seed differs.
    assert {e.episode_id for e in sample_per_category(eps[::-1], 3, seed=1)} == {
        e.episode_id for e in a
    }
    assert {e.episode_id for e in sample_per_category(eps, 3, seed=2)} != {e.episode_id for e in a}
    assert sample_per_category(eps, None) == eps


def test_picture_sample_covers_categories():
    eps = make_fake_episodes(40)
    ids = picture_sample(eps, 4, seed=0)
    cats = {(e.path_type, e.difficulty) for e in eps if e.episode_id in ids}
    assert len(ids) == 4 and len(cats) == 4
    assert picture_sample(eps, 0, seed=0) == []


def test_episodes_path_resolution(tmp_path):
    assert str(resolve_episodes_path(None, "data/x")) == "data/x/test.json.gz"
    assert str(resolve_episodes_path("data/x/val.zarr", "d")) == "data/x/val.json.gz"
    assert str(resolve_episodes_path("eps.json.gz", "d")) == "eps.json.gz"


def test_missing_and_foreign_episode_files(tmp_path):
    with pytest.raises(IgnavError, match="does not exist"):
        load_eval_episodes(tmp_path / "nope.json.gz")
    f = tmp_path / "gibson.json.gz"  # a Habitat file of another simulator
    write_gibson_episodes(f)
    with pytest.raises(IgnavError) as err:
        load_eval_episodes(f)
    assert "gibson" in str(err.value) and "gridhouse/<seed>" in str(err.value)


def test_bad_checkpoints(tmp_path):
    with pytest.raises(IgnavError, match="does not exist"):
        load_learned_module(tmp_path / "missing.ckpt")
    with pytest.raises(IgnavError, match="does not exist"):
        load_learned_module(tmp_path)  # a dir without checkpoints/last.ckpt
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(IgnavError, match="not a PyTorch checkpoint"):
        load_learned_module(junk)
    other = tmp_path / "other.ckpt"
    torch.save({"state_dict": {"backbone.weight": torch.zeros(1)}, "epoch": 3}, other)
    with pytest.raises(IgnavError, match="not an ignav checkpoint"):
        load_learned_module(other)


def test_video_and_path_png(tmp_path):
    ego = np.zeros((16, 16, 3), np.uint8)
    top = np.full((33, 20, 3), 128, np.uint8)
    frame = compose_frame([ego, ego, top])
    assert frame.shape[0] == 16 and frame.shape[1] > 32
    path = write_video(tmp_path / "ep", [frame, 255 - frame], fps=4, fmt="gif")
    assert path.suffix == ".gif" and path.stat().st_size > 0
    import imageio.v3 as iio

    frames = iio.imread(path, index=None)
    assert frames.shape[0] == 2
    png = save_path_figure(tmp_path / "p.png", top, top, "title")
    assert png.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(IgnavError, match=r"video\.format"):
        write_video(tmp_path / "x", [frame], fmt="avi")


def test_run_directory_resolves_to_the_checkpoint_its_test_used(tmp_path):
    ckpts = tmp_path / "run" / "checkpoints"
    ckpts.mkdir(parents=True)
    state = {"monitor": "val/acc", "best_model_path": "/moved/away/checkpoints/epoch_003.ckpt"}
    latest = {"monitor": None, "best_model_path": str(ckpts / "last.ckpt")}
    torch.save(
        {"callbacks": {"ModelCheckpoint{a}": latest, "ModelCheckpoint{b}": state}},
        ckpts / "last.ckpt",
    )
    assert resolve_checkpoint(tmp_path / "run") == ckpts / "last.ckpt"  # best file not there
    torch.save({}, ckpts / "epoch_003.ckpt")
    assert resolve_checkpoint(tmp_path / "run") == ckpts / "epoch_003.ckpt"
    assert resolve_checkpoint(ckpts / "last.ckpt") == ckpts / "last.ckpt"  # a file is taken as is
