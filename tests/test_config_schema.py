"""Each app's config is checked once, where it is read: one `error:` line naming key, value and fix."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import ignav.train  # noqa: F401  (registers the run-dir resolver)
from ignav.config_schema import SCHEMAS, Rule, missing_keys, problem, validate
from ignav.errors import IgnavError

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def _compose(app: str, overrides=()):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(app, overrides=list(overrides))


@pytest.fixture
def no_cuda(monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


@pytest.mark.parametrize(
    ("app", "overrides"),
    [
        ("collect", []),
        ("collect", ["data=smoke", "split=test", "workers=2"]),
        ("features", []),
        ("evaluate", []),
        ("evaluate", ["num_per_category=3", "eval.online.context_length=4", "video.format=auto"]),
        *[("train", [f"+experiment={e}"]) for e in EXPERIMENTS],
        ("train", []),
        ("train", ["train=false", "trainer.max_epochs=0"]),  # testing a checkpoint trains nothing
        ("dagger", []),
        ("dagger", ["+experiment=dagger_smoke"]),
        ("dagger", ["+experiment=dagger_study", "dagger.beta.schedule=[0.5,0.25,0]"]),
        ("pretrain", []),
        *[("pretrain", [f"+experiment={e}"]) for e in EXPERIMENTS if e.startswith("pretrain_")],
        ("stop_detector", []),
        ("stop_detector", ["detector.pairs.lookalike=4"]),
    ],
    ids=str,
)
def test_shipped_configs_pass_and_every_schema_key_exists(app, overrides, no_cuda):
    cfg = _compose(app, overrides)
    validate(cfg, SCHEMAS[app])
    # A key renamed in conf/ but not here would leave its rule checking nothing.
    assert missing_keys(cfg, SCHEMAS[app]) == []


BAD = [
    # collect
    (
        "collect",
        "data.image_size=-64",
        "data.image_size=-64 is not valid (frame size in pixels): expected an integer >= 1, "
        "e.g. data.image_size=128",
    ),
    (
        "collect",
        "data.image_size=abc",
        "data.image_size=abc is not valid (frame size in pixels): expected an integer >= 1, "
        "e.g. data.image_size=128",
    ),
    (
        "collect",
        "data.seed=abc",
        "data.seed=abc is not valid (episode sampling seed): expected an integer, e.g. data.seed=0",
    ),
    (
        "collect",
        "data.episodes_per_category.train=-1",
        "data.episodes_per_category.train=-1 is not valid (episodes per scene per path type x "
        "difficulty): expected an integer >= 1, e.g. data.episodes_per_category.train=1",
    ),
    (
        "collect",
        "data.episodes_per_category.val=0",
        "data.episodes_per_category.val=0 is not valid",
    ),
    (
        "collect",
        "data.scenes.train.count=0",
        "data.scenes.train.count=0 is not valid (number of scenes of the split): expected an "
        "integer >= 1, e.g. data.scenes.train.count=2",
    ),
    (
        "collect",
        "workers=abc",
        "workers=abc is not valid (worker processes): expected an integer >= 1, or auto, "
        "e.g. workers=auto",
    ),
    ("collect", "workers=0", "workers=0 is not valid"),
    ("collect", "workers=true", "workers=true is not valid"),
    (
        "collect",
        "sim.hfov_deg=0",
        "sim.hfov_deg=0 is not valid (horizontal field of view in degrees): expected a number "
        ">= 1 and <= 170, e.g. sim.hfov_deg=90.0",
    ),
    (
        "collect",
        "sim.camera_height=3",
        "sim.camera_height=3 is not valid (camera height in metres)",
    ),
    ("evaluate", "sim.step_limits.easy=0", "sim.step_limits.easy=0 is not valid"),
    ("train", "sim.success_distance=-1", "sim.success_distance=-1 is not valid"),
    # features
    (
        "features",
        "batch_size=0",
        "batch_size=0 is not valid (frames per encoder batch): expected an integer >= 1, "
        "e.g. batch_size=64",
    ),
    (
        "features",
        "device=cuda",
        "device=cuda is not valid (torch device): CUDA is not available on this machine "
        "(torch.cuda.is_available() is False); use device=cpu or device=auto",
    ),
    ("features", "device=gpu", "device=gpu is not valid (torch device): expected auto | cpu"),
    # train
    (
        "train",
        "trainer.max_epochs=-1",
        "trainer.max_epochs=-1 is not valid (epochs to train; to test a checkpoint without "
        "training use train=false ckpt_path=<run>): expected an integer >= 1, or null, "
        "e.g. trainer.max_epochs=20",
    ),
    ("train", "trainer.max_epochs=0", "trainer.max_epochs=0 is not valid"),
    (
        "train",
        "datamodule.batch_size=abc",
        "datamodule.batch_size=abc is not valid (windows per batch): expected an integer >= 1, "
        "e.g. datamodule.batch_size=16",
    ),
    (
        "train",
        "datamodule.context_length=-4",
        "datamodule.context_length=-4 is not valid (window length T): expected an integer >= 1, "
        "e.g. datamodule.context_length=8",
    ),
    (
        "train",
        "datamodule.source=pixels",
        "datamodule.source=pixels is not valid (cached features, or images encoded on the fly): "
        "expected one of features | images, e.g. datamodule.source=features",
    ),
    (
        "train",
        "datamodule.image_size=0",
        "datamodule.image_size=0 is not valid (with source=images",
    ),
    ("train", "encoder.trainable=maybe", "encoder.trainable=maybe is not valid (train the encoder"),
    (
        "train",
        "model.optimizer.lr=-1",
        "model.optimizer.lr=-1 is not valid (learning rate): expected a number > 0, "
        "e.g. model.optimizer.lr=0.0005",
    ),
    ("train", "model.optimizer.lr=nan", "model.optimizer.lr=nan is not valid"),
    (
        "train",
        "seed=abc",
        "seed=abc is not valid (run seed): expected an integer, e.g. seed=0",
    ),
    ("train", "data.image_size=0", "data.image_size=0 is not valid"),
    (
        "train",
        "datamodule.windows_per_trajectory=0",
        "datamodule.windows_per_trajectory=0 is not valid (random training windows per trajectory "
        "per epoch; proportional: ceil(steps / T)): expected an integer >= 1, or proportional, "
        "e.g. datamodule.windows_per_trajectory=1",
    ),
    (
        "train",
        "datamodule.windows_per_trajectory=all",
        "datamodule.windows_per_trajectory=all is not valid",
    ),
    # evaluate
    (
        "evaluate",
        "num_per_category=0",
        "num_per_category=0 is not valid (episodes per path type x difficulty; null: all): "
        "expected an integer >= 1, or null, e.g. num_per_category=10",
    ),
    ("evaluate", "num_per_category=abc", "num_per_category=abc is not valid"),
    ("evaluate", "num_per_category=-3", "num_per_category=-3 is not valid"),
    (
        "evaluate",
        "eval.online.context_length=0",
        "eval.online.context_length=0 is not valid (FIFO length T; null: the checkpoint's T): "
        "expected an integer >= 1, or null, e.g. eval.online.context_length=null",
    ),
    (
        "evaluate",
        "device=cuda",
        "device=cuda is not valid (torch device): CUDA is not available on this machine",
    ),
    (
        "evaluate",
        "video.format=mkv",
        "video.format=mkv is not valid: expected one of gif | mp4 | auto, e.g. video.format=gif",
    ),
    ("evaluate", "eval.online.batch_size=0", "eval.online.batch_size=0 is not valid"),
    (
        "evaluate",
        "eval.stop=never",
        "eval.stop=never is not valid (stop rule at rollout time): expected one of "
        "sample | argmax | prob | head | oracle | oracle_view | oracle_seen | detector | tracking, e.g. eval.stop=sample",
    ),
    (
        "evaluate",
        "eval.stop_prob=1",
        "eval.stop_prob=1 is not valid (the STOP probability from which the prob rule stops; "
        "eval.stop=prob): give one below 1: no probability exceeds 1, e.g. eval.stop_prob=0.3",
    ),
    (
        "evaluate",
        "eval.stop_prob=0",
        "eval.stop_prob=0 is not valid (the STOP probability from which the prob rule stops; "
        "eval.stop=prob): expected a number > 0, e.g. eval.stop_prob=0.3",
    ),
    (
        "evaluate",
        "eval.stop_head.tau=0",
        "eval.stop_head.tau=0 is not valid (distance (m) below which the head rule counts a step; "
        "eval.stop=head): expected a number > 0, e.g. eval.stop_head.tau=1.0",
    ),
    (
        "evaluate",
        "eval.stop_head.n=0",
        "eval.stop_head.n=0 is not valid (consecutive steps below tau before STOP; eval.stop=head): "
        "expected an integer >= 1, e.g. eval.stop_head.n=2",
    ),
    (
        "train",
        "model.distance_weight=-0.5",
        "model.distance_weight=-0.5 is not valid",
    ),
    (
        "train",
        "model.inputs=[goal_pose,gps]",
        "model.inputs=[goal_pose, gps] is not valid (per-step extra policy inputs; []: none (the "
        "paper's model)): unknown input 'gps'; choose from goal_pose | goal_pose_in_view | "
        "goal_bearing_in_view | goal_in_view | goal_overlap | collided | goal_estimate | goal_tracked, "
        "e.g. model.inputs=[goal_pose]",
    ),
    ("train", "model.inputs=goal_pose", "model.inputs=goal_pose is not valid"),
    ("train", "model.inputs=[collided,collided]", "model.inputs=[collided, collided] is not valid"),
    ("evaluate", "eval.inputs=[gps]", "eval.inputs=[gps] is not valid"),
    # pretrain and stop_detector
    (
        "pretrain",
        "pretrain.lr=-1",
        "pretrain.lr=-1 is not valid (the head's learning rate): expected a number > 0, "
        "e.g. pretrain.lr=0.001",
    ),
    ("pretrain", "pretrain.lr=abc", "pretrain.lr=abc is not valid (the head's learning rate)"),
    (
        "pretrain",
        "pretrain.steps=abc",
        "pretrain.steps=abc is not valid (optimiser steps): expected an integer >= 1, "
        "e.g. pretrain.steps=3000",
    ),
    ("pretrain", "pretrain.visible_share=1.5", "pretrain.visible_share=1.5 is not valid"),
    ("pretrain", "pretrain.encoder_lr=0", "pretrain.encoder_lr=0 is not valid"),
    ("stop_detector", "detector.lr=abc", "detector.lr=abc is not valid (the head's learning rate)"),
    ("stop_detector", "detector.lr=-1", "detector.lr=-1 is not valid"),
    ("stop_detector", "detector.steps=1.5", "detector.steps=1.5 is not valid (optimiser steps)"),
    ("stop_detector", "detector.pairs.near=-1", "detector.pairs.near=-1 is not valid"),
    (
        "evaluate",
        "eval.in_view_probe_threshold=1.0",
        "eval.in_view_probe_threshold=1.0 is not valid (the probability above which the in-view "
        "probe says 'in view'): give one below 1: at 1 the probe never says 'in view'",
    ),
]


@pytest.mark.parametrize(("app", "override", "message"), BAD, ids=[f"{a}:{o}" for a, o, _ in BAD])
def test_bad_values_give_one_line_naming_key_value_and_fix(app, override, message, no_cuda):
    cfg = _compose(app, ["+experiment=smoke", override] if app == "train" else [override])
    with pytest.raises(IgnavError) as info:
        validate(cfg, SCHEMAS[app])
    text = str(info.value)
    assert text.startswith(message), text
    assert "\n" not in text


def test_cuda_is_accepted_where_it_exists(monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    validate(_compose("features", ["device=cuda:1"]), SCHEMAS["features"])
    with pytest.raises(IgnavError, match=r"device=cuda:2 is not valid .* has 2 CUDA device"):
        validate(_compose("evaluate", ["device=cuda:2"]), SCHEMAS["evaluate"])


def test_mp4_without_imageio_ffmpeg_is_refused_up_front(monkeypatch):
    import ignav.eval.video

    monkeypatch.setattr(ignav.eval.video, "mp4_available", lambda: False)
    with pytest.raises(IgnavError, match=r"video\.format=mp4 needs imageio-ffmpeg"):
        validate(_compose("evaluate", ["video.format=mp4"]), SCHEMAS["evaluate"])
    validate(_compose("evaluate", ["video.format=auto"]), SCHEMAS["evaluate"])


@pytest.mark.parametrize(
    ("rule", "good", "bad"),
    [
        (Rule("k", "int", ge=1), [1, 7], [0, -1, 1.0, True, "1", None]),
        (
            Rule("k", "float", gt=0, le=1),
            [1, 0.5, 1e-9],
            [0, 1.5, float("inf"), float("nan"), False],
        ),
        (Rule("k", "int", ge=1, special=("auto",)), [3, "auto"], ["Auto", 0]),
        (Rule("k", "int", nullable=True), [None, -5], ["null", 2.5]),
        (Rule("k", "str", choices=("a", "b")), ["a"], ["c", 1]),
        (Rule("k", "bool"), [True, False], [0, "true"]),
    ],
)
def test_rule_semantics(rule, good, bad):
    assert [problem(rule, v) for v in good] == [None] * len(good)
    assert all(problem(rule, v) for v in bad)


def test_wildcards_absent_keys_and_conditions():
    cfg = OmegaConf.create({"a": {"x": {"n": 1}, "y": {"n": 0}}, "train": False, "m": -1})
    with pytest.raises(IgnavError, match=r"^a\.y\.n=0 is not valid"):
        validate(cfg, [Rule("a.*.n", "int", ge=1)])
    validate(cfg, [Rule("absent.key", "int", ge=1), Rule("a.*.missing", "int")])
    assert missing_keys(cfg, [Rule("absent.key", "int"), Rule("a.*.n", "int")]) == ["absent.key"]
    validate(cfg, [Rule("m", "int", ge=1, when=lambda c: bool(c.train))])
    with pytest.raises(IgnavError, match="m=-1"):
        validate(cfg, [Rule("m", "int", ge=1, when=lambda c: not c.train)])


# ---------------------------------------------------------------------------- end to end
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "offline", "CUDA_VISIBLE_DEVICES": ""}


def _run(module: str, tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, f"paths.root_dir={tmp_path}", *args],
        env=ENV,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )


# One refused command per app end to end (each starts a Python process); every rule's message is
# checked in process above.
E2E = [
    ("ignav.collect", ("data=smoke", "data.image_size=-64"), "data.image_size=-64 is not valid"),
    ("ignav.features", ("data=smoke", "batch_size=0"), "batch_size=0 is not valid"),
    ("ignav.train", ("+experiment=smoke", "trainer.max_epochs=0"), "trainer.max_epochs=0 is not"),
    ("ignav.evaluate", ("agent=expert", "video.format=mkv"), "video.format=mkv is not valid"),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("module", "args", "message"), E2E, ids=[f"{m}:{a[-1]}" for m, a, _ in E2E]
)
def test_apps_exit_2_with_one_error_line_and_write_nothing(tmp_path, module, args, message):
    proc = _run(module, tmp_path, *args)
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), proc.stderr[-3000:]
    assert not (tmp_path / "data").exists()  # no store, work folder or episode file begun
