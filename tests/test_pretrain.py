"""ignav.pretrain: weights + manifest that the encoder loads, resume equivalence, bad input, configs,
the shipped GridHouse-pretrained encoder and the command that rebuilds it."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from app_runner import run_app
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import ignav.models.pretrainer as pretrainer
from ignav.errors import IgnavError
from ignav.models.encoder import ASSETS, FrozenEncoder, build_encoder

ROOT = Path(__file__).parents[1]
CONF = str(ROOT / "conf")
SHIPPED = ASSETS / "encoders" / "tiny_gridhouse"
SMALL = [
    "pretrain.places=3",
    "pretrain.slots=1",
    "pretrain.refresh_every=3",
    "pretrain.batch_size=12",
    "pretrain.retrieval=3",
    "pretrain.render_size=32",
    "pretrain.image_size=28",
    "pretrain.eval.scenes=1",
    "pretrain.progress=false",
    "pretrain.warmup=2",
    "logger=none",
]


def _cfg(out_dir, *overrides, small=True):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "pretrain",
            overrides=[f"pretrain.out_dir={out_dir}", *(SMALL if small else []), *overrides],
        )
    cfg.paths.output_dir = str(out_dir)  # what hydra.runtime.output_dir would be
    return cfg


def _encoder(weights, image_size=28, **fields):
    hf = {"hidden_size": 32, "num_hidden_layers": 2, "num_attention_heads": 2, **fields}
    return FrozenEncoder(
        "tiny", hf, True, str(weights), {"blocks": 2, "pool": "grid2"}, image_size, "fp32"
    )


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory):
    out = tmp_path_factory.mktemp("pt") / "enc"
    with torch.random.fork_rng(devices=[]):
        torch.set_num_threads(1)
        manifest = pretrainer.pretrain(_cfg(out, "pretrain.steps=4", "logger=csv"), "cmd x")
    return out, manifest


def test_writes_weights_and_a_manifest_the_encoder_loads(pretrained):
    out, manifest = pretrained
    assert (out / "model.safetensors").is_file() and (out / "config.json").is_file()
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk == json.loads(json.dumps(manifest))
    assert (
        manifest["steps"] == 4 and manifest["image_size"] == 28 and manifest["command"] == "cmd x"
    )
    lo, hi = manifest["scenes"]["train_range"]
    assert (lo, hi) == (0, 100000) and all(lo <= s < hi for s in manifest["scenes"]["train_seen"])
    assert manifest["scenes"]["heldout_val"] == [100000]
    m = manifest["heldout_metrics"]
    assert 0 <= m["stop_f1"] <= 1 and 0 <= m["retrieval_top1"] <= 1 and m["pairs"] > 0
    assert len(manifest["first_losses"]) == 4
    enc = _encoder(out)
    assert enc.weights_id.startswith("pt-") and enc.dim == 192
    state = torch.load(out / "checkpoint.pt", weights_only=False)["encoder"]
    assert all(torch.equal(state[k], v) for k, v in enc.model.state_dict().items())
    rand = _encoder(out).model.state_dict()  # loading is deterministic ...
    seeded = FrozenEncoder("tiny", enc.hf_config, False, None, enc.recipe, 28, "fp32").model
    assert any(not torch.equal(rand[k], v) for k, v in seeded.state_dict().items())  # ... trained
    assert list((out / "csv").rglob("metrics.csv")), "curves go to the configured logger"


def test_weights_of_another_image_size_architecture_or_nowhere_are_refused(pretrained, tmp_path):
    out, _ = pretrained
    with pytest.raises(IgnavError, match=r"image_size=28 .* encoder\.image_size=56; set encoder"):
        _encoder(out, image_size=56)
    with pytest.raises(IgnavError, match=r"hidden_size=32 but encoder\.hf_config\.hidden_size=64"):
        _encoder(out, hidden_size=64)
    with pytest.raises(IgnavError, match="not found"):
        _encoder(tmp_path / "nope")


@pytest.mark.slow
def test_interrupted_pretraining_resumes_to_the_same_weights(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    full = pretrainer.pretrain(_cfg(tmp_path / "a", "pretrain.steps=6"), "a")
    calls = {"n": 0}
    real = pretrainer.train_step

    def dies_after_four(*args, **kwargs):
        if calls["n"] == 4:
            raise KeyboardInterrupt  # as if the process were stopped after step 4
        calls["n"] += 1
        return real(*args, **kwargs)

    cfg = _cfg(tmp_path / "b", "pretrain.steps=6", "pretrain.ckpt_every=2")
    monkeypatch.setattr(pretrainer, "train_step", dies_after_four)
    with pytest.raises(KeyboardInterrupt):
        pretrainer.pretrain(cfg, "b")
    assert torch.load(tmp_path / "b/checkpoint.pt", weights_only=False)["step"] == 4
    assert not (tmp_path / "b/manifest.json").exists()
    monkeypatch.setattr(pretrainer, "train_step", real)
    resumed = pretrainer.pretrain(cfg, "b")
    assert resumed["first_losses"] == full["first_losses"]
    a = torch.load(tmp_path / "a/checkpoint.pt", weights_only=False)
    b = torch.load(tmp_path / "b/checkpoint.pt", weights_only=False)
    assert all(torch.equal(a["encoder"][k], b["encoder"][k]) for k in a["encoder"])
    assert resumed["heldout_metrics"] == full["heldout_metrics"]
    # Finished: the same command does nothing; fewer steps or another config are refused.
    assert pretrainer.pretrain(cfg, "b") is None
    with pytest.raises(IgnavError, match="already holds a finished pretraining"):
        pretrainer.pretrain(_cfg(tmp_path / "b", "pretrain.steps=5"), "b")
    with pytest.raises(IgnavError, match="another config"):
        pretrainer.pretrain(_cfg(tmp_path / "b", "pretrain.steps=8", "pretrain.lr=0.01"), "b")


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("pretrain.train_scenes.count=100001", r"leaves the train split.*count <= 100000"),
        ("pretrain.train_scenes.seed_start=150000", "never uses val/test scenes"),
        ("pretrain.render_size=16", "render at least at the encoder's size"),
        ("pretrain.steps=0", "must be >= 1"),
    ],
)
def test_bad_settings_are_refused(tmp_path, override, message):
    with pytest.raises(IgnavError, match=message):
        pretrainer.pretrain(_cfg(tmp_path / "x", override), "x")


@pytest.mark.slow
def test_cli_bad_input_is_one_error_line(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "ignav.pretrain",
            f"pretrain.out_dir={tmp_path}/o",
            "pretrain.train_scenes.seed_start=200000",
            "logger=none",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert out.returncode == 2, out.stderr
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "train split" in errors[0]
    assert not (tmp_path / "o/checkpoint.pt").exists()


@pytest.mark.parametrize("bad", ["pretrain.visible_share=1.5", "pretrain.slots=0"])
def test_refused_sampler_settings_leave_no_out_dir(tmp_path, bad):
    out = run_app("ignav.pretrain", f"pretrain.out_dir={tmp_path}/o", bad, "logger=none", cwd=ROOT)
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: pretrain"), out.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "experiment", ["pretrain_tiny128", "pretrain_tiny_headonly", "pretrain_fused_cnn"]
)
def test_pretrain_experiments_compose(tmp_path, experiment):
    cfg = _cfg(tmp_path, f"+experiment={experiment}", small=False)
    OmegaConf.to_container(cfg, resolve=True)
    if experiment == "pretrain_tiny128":
        assert (cfg.pretrain.render_size, cfg.encoder.image_size) == (128, 126)
    elif experiment == "pretrain_fused_cnn":
        assert cfg.encoder.name == "fused_cnn" and cfg.encoder.image_size == 64
        assert cfg.pretrain.retrieval == 0
    else:
        assert cfg.pretrain.freeze_encoder and cfg.pretrain.name == "tiny_random_headonly"


FUSED_SMALL = [
    "+experiment=pretrain_fused_cnn",
    "pretrain.render_size=32",
    "pretrain.image_size=32",
    "pretrain.retrieval=0",
]


def _fused(weights, image_size=32, **kw):
    from ignav.models.fused_cnn import FusedCNNEncoder

    return FusedCNNEncoder(pretrained=True, weights=str(weights), image_size=image_size, **kw)


def test_the_goal_fused_cnn_pretrains_and_its_weights_load(tmp_path):
    out = tmp_path / "fused"
    torch.set_num_threads(1)
    manifest = pretrainer.pretrain(_cfg(out, *FUSED_SMALL, "pretrain.steps=3"), "cmd f")
    assert manifest["encoder"]["goal_fused"] and manifest["image_size"] == 32
    m = manifest["heldout_metrics"]
    assert "retrieval_top1" not in m and m["pairs"] > 0 and 0 <= m["stop_f1"] <= 1
    assert "retrieval" not in manifest["objective"]["loss_weights"]
    trained = torch.load(out / "checkpoint.pt", weights_only=False)["encoder"]
    enc = _fused(out)
    assert enc.weights_id.startswith("pt-") and ".pt-" in enc.key
    assert all(torch.equal(trained[k], v) for k, v in enc.model.state_dict().items())
    from ignav.models.fused_cnn import FusedCNNEncoder

    seeded = FusedCNNEncoder(image_size=32).model.state_dict()
    assert any(not torch.equal(seeded[k], v) for k, v in trained.items())  # it trained
    # Frozen pretrained weights stay out of checkpoints and are refilled from the directory.
    assert not any(k.startswith("model.") for k in enc.state_dict())
    x = torch.from_numpy(np.random.default_rng(0).integers(0, 255, (2, 32, 32, 3), np.uint8))
    assert enc(x, x).shape == (2, enc.dim)
    # Bad weights: another image size, another shape, another family, nothing there.
    with pytest.raises(IgnavError, match=r"image_size=32 but encoder\.image_size=64"):
        _fused(out, image_size=64)
    with pytest.raises(IgnavError, match=r"layers=\[\[32, 4, 4\].* set encoder\.layers"):
        _fused(out, layers=[[16, 4, 4], [64, 3, 2], [64, 3, 2]])
    with pytest.raises(IgnavError, match="no goal-fused CNN weights"):
        _fused(tmp_path / "nope")
    with pytest.raises(IgnavError, match="another architecture"):
        _fused(SHIPPED, image_size=32)  # the shipped DINOv2-architecture `tiny` weights


def test_the_fused_pretraining_builds_what_the_shipped_fused_encoder_config_loads(tmp_path):
    pre = _cfg(tmp_path, "+experiment=pretrain_fused_cnn", small=False)
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        shipped = compose("train", overrides=["encoder=fused_cnn_gridhouse"]).encoder

    def arch(enc):
        return OmegaConf.to_container(enc.layers), enc.dim, enc.image_size

    assert arch(pre.encoder) == arch(shipped)  # the architecture the weights must match
    assert (
        shipped.pretrained and not pre.encoder.pretrained
    )  # pretraining starts from seeded weights


@pytest.mark.parametrize(
    ("experiment", "encoder", "size"),
    [("quickstart_tiny_gridhouse", "tiny_gridhouse", 56),
     ("quickstart", "fused_cnn_gridhouse", 64)],
)  # fmt: skip
def test_quickstart_with_a_shipped_encoder_composes(experiment, encoder, size):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("train", overrides=[f"+experiment={experiment}"])
    assert cfg.encoder.name == encoder and cfg.encoder.pretrained
    assert cfg.data.name == "quickstart" and cfg.encoder.image_size == size


SHIPPED_ALL = ["tiny_gridhouse", "fused_cnn_gridhouse"]


@pytest.mark.parametrize("name", SHIPPED_ALL)
def test_shipped_encoder_is_small_has_a_manifest_and_loads(name):
    shipped = ASSETS / "encoders" / name
    manifest = json.loads((shipped / "manifest.json").read_text())
    size = sum(p.stat().st_size for p in shipped.iterdir())
    assert size <= 5 * 2**20, size
    assert manifest["command"].startswith("python -m ignav.pretrain")
    assert manifest["scenes"]["train_range"][1] <= 100000  # train-split scenes only
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("features", overrides=[f"encoder={name}", "encoder.dtype=fp32"])
    enc = build_encoder(cfg.encoder)
    assert enc.image_size == manifest["image_size"] and enc.weights_id.startswith("pt-")
    x = torch.from_numpy(np.random.default_rng(0).integers(0, 255, (2, 128, 128, 3), np.uint8))
    out = enc(x, x) if enc.goal_fused else enc(x)
    assert out.shape == (2, enc.dim) and torch.isfinite(out).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_ALL)
def test_the_manifest_command_reproduces_the_start_of_the_shipped_pretraining(tmp_path, name):
    manifest = json.loads((ASSETS / "encoders" / name / "manifest.json").read_text())
    argv = shlex.split(manifest["command"])
    assert argv[:3] == ["python", "-m", "ignav.pretrain"]
    n = 3
    # Progress bars and Hydra's run directory do not change what is trained.
    skip = ("pretrain.progress", "hydra.")
    overrides = [a for a in argv[3:] if not a.startswith(skip)]
    cfg = _cfg(
        tmp_path / "re",
        *overrides,
        f"pretrain.steps={n}",
        "pretrain.eval.scenes=1",
        "pretrain.progress=false",
        "logger=none",
        small=False,
    )
    torch.set_num_threads(1)
    rebuilt = pretrainer.pretrain(cfg, "rebuild")
    assert rebuilt["first_losses"] == pytest.approx(manifest["first_losses"][:n], rel=1e-4)
    assert rebuilt["image_size"] == manifest["image_size"]


@pytest.mark.slow
def test_features_and_training_run_on_pretrained_weights(pretrained, tiny_data_dir, tmp_path):
    import shutil

    from ignav.data.features_cache import feature_keys
    from ignav.data.store import TrajectoryStore
    from ignav.training import feature_job, run

    out, _ = pretrained
    data = tmp_path / "smoke"
    shutil.copytree(tiny_data_dir, data)
    enc = [
        "encoder=tiny",
        "encoder.pretrained=true",
        f"encoder.weights={out}",
        "encoder.image_size=28",
        "encoder.dtype=fp32",
    ]
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        fcfg = compose("features", overrides=[*enc, "data=smoke", f"data.dir={data}"])
        tcfg = compose(
            "train",
            overrides=[
                "+experiment=smoke",
                "logger=none",
                f"data.dir={data}",
                "build_data=false",
                "trainer.max_steps=2",
                "test=false",
                *enc,
            ],
        )
    (key,) = set(feature_job(fcfg))
    assert key.startswith("tiny.pt-") and key in feature_keys(
        TrajectoryStore.open(data / "train.zarr")
    )
    tcfg.paths.output_dir = str(tmp_path / "run")
    result = run(tcfg)
    assert Path(result["last_ckpt"]).is_file()


def test_bench_reports_throughput_and_the_sim_share(tmp_path):
    from ignav.bench.pretrain import _measure

    torch.set_num_threads(1)
    small = [a for a in SMALL if not a.startswith(("pretrain.refresh_every", "pretrain.slots"))]
    r = _measure(
        [f"pretrain.out_dir={tmp_path}", *small, "pretrain.slots=2", "pretrain.refresh_every=4"], 1
    )
    assert r["steps"] == 2 and r["samples_per_s"] > 0 and 0 < r["sim_share"] < 1
    assert r["bank_build_s"] > 0 and (r["render_size"], r["image_size"]) == (32, 28)


def test_pair_metrics_on_a_hand_made_case():
    from ignav.models.pretrain import pair_metrics

    deg = np.radians
    true = np.array([deg(20), deg(-30), deg(10), deg(170)], np.float32)
    pred = np.array([deg(30), deg(-20), deg(-10), deg(0)])  # errors 10, 10, 20 (wrong side), 170
    out = {
        "bearing": np.stack([np.cos(pred), np.sin(pred)], 1),
        "dheading": np.stack([np.cos(pred), np.sin(pred)], 1),
        "stop": np.array([1.0, -1.0, 1.0, -1.0]),
        "visible": np.array([1.0, 1.0, 1.0, -1.0]),
        "geodesic": np.log1p(np.array([1.0, 2.0, 3.0, 4.0])),
    }
    t = {
        "bearing": true,
        "dheading": true,
        "stop": np.array([1.0, 0.0, 0.0, 0.0]),
        "visible": np.array([1.0, 1.0, 1.0, 0.0]),
        "geodesic": np.array([1.0, 2.0, 3.0, 5.0]),
    }
    m = pair_metrics(out, t)
    assert m["visible_pairs"] == 3 and m["bearing_err_visible_deg"] == pytest.approx(40 / 3)
    assert m["bearing_err_visible_ahead_deg"] == pytest.approx(20.0)  # mean |bearing|, in view
    assert m["bearing_side_acc_visible"] == pytest.approx(2 / 3)
    assert m["bearing_err_deg"] == pytest.approx(210 / 4, rel=1e-5)
    assert (m["stop_precision"], m["stop_recall"]) == (0.5, 1.0) and m["visible_f1"] == 1.0


def test_visible_share_enters_the_fingerprint_only_when_set(tmp_path):
    plain = pretrainer._fingerprint(_cfg(tmp_path / "x"))
    assert "visible_share" not in plain["pretrain"]  # older checkpoints keep resuming
    half = pretrainer._fingerprint(_cfg(tmp_path / "x", "pretrain.visible_share=0.5"))
    assert half["pretrain"]["visible_share"] == 0.5


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_rerunning_a_finished_pretraining_is_a_no_op_that_says_so(pretrained, tmp_path):
    out, _ = pretrained
    before = _files(out)
    args = (f"pretrain.out_dir={out}", *SMALL, "pretrain.steps=4", "logger=csv")
    proc = run_app("ignav.pretrain", *args, f"hydra.run.dir={tmp_path}/run", cwd=ROOT)
    assert proc.returncode == 0 and proc.stderr.strip() == "", proc.stderr
    assert proc.stdout.strip().splitlines() == [
        f"ignav.pretrain: {out} already holds this finished pretraining (4 steps); nothing to do"
    ]
    assert _files(out) == before


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ("pretrain.lr=-1", "pretrain.lr=-1 is not valid (the head's learning rate)"),
        ("pretrain.lr=abc", "pretrain.lr=abc is not valid"),
        ("pretrain.steps=abc", "pretrain.steps=abc is not valid (optimiser steps)"),
    ],
)
def test_bad_values_are_one_line_and_leave_nothing(tmp_path, bad, message):
    (tmp_path / "root").mkdir()
    proc = run_app(
        "ignav.pretrain", f"paths.root_dir={tmp_path}/root", bad, "logger=none", cwd=tmp_path
    )
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith(f"error: {message}"), lines
    assert list(tmp_path.rglob("*")) == [tmp_path / "root"]  # no run folder, no out_dir


def test_the_fingerprint_holds_paths_under_the_root_relative_and_old_checkpoints_resume(tmp_path):
    def fingerprint(root, legacy=False):
        weights = f"encoder.weights={root}/weights/enc"
        return pretrainer._fingerprint(_cfg(tmp_path, f"paths.root_dir={root}", weights), legacy)

    moved = fingerprint(tmp_path / "a")
    assert moved == fingerprint(tmp_path / "b")  # a root moved elsewhere: the same pretraining
    assert moved["encoder"]["weights"] == "<root>/weights/enc"
    assert (
        fingerprint(tmp_path / "a", legacy=True)["encoder"]["weights"]
        == f"{tmp_path}/a/weights/enc"
    )
    assert pretrainer._fingerprint(_cfg(tmp_path)) == pretrainer._fingerprint(_cfg(tmp_path), True)
    # A checkpoint holding the fingerprint as taken before (absolute paths) is still this run's.
    out = tmp_path / "out"
    out.mkdir()
    torch.save({"fingerprint": fingerprint(tmp_path / "a", True)}, out / pretrainer.CKPT)
    state = pretrainer._load_checkpoint(out, moved, fingerprint(tmp_path / "a", True))
    assert state["fingerprint"] == fingerprint(tmp_path / "a", True)
    with pytest.raises(IgnavError, match="another config"):
        pretrainer._load_checkpoint(out, moved, fingerprint(tmp_path / "b", True))
