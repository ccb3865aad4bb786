"""localizer=learned: the renderer's column targets, the network, its training (resume, no-op rerun,
rebuild of the shipped weights), the localiser on the geometric fit, and its refusals."""

from __future__ import annotations

import copy
import json
import math
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from app_runner import run_app
from hydra import compose, initialize_config_dir

from ignav.config_schema import SCHEMAS, missing_keys, validate
from ignav.data.column_pairs import ColumnPairSpec, column_batch, column_matches, horizon_depth
from ignav.errors import IgnavError
from ignav.localize import Camera, build_localizer
from ignav.localize.geometric import STATS, estimate_from_stats, fit_batch
from ignav.localize.learned import LearnedConfig, LearnedLocalizer, analyses
from ignav.localize.trainer import train_localizer
from ignav.models.column_net import ColumnNet, ColumnNetConfig
from ignav.models.encoder import ASSETS
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.visibility import surface_points

ROOT = Path(__file__).parents[2]
CONF = str(ROOT / "conf")
SHIPPED = ASSETS / "localizers" / "column_net_gridhouse"
SCENE = 100000  # a val-split scene
SMALL = [
    "pretrain.scenes_per_step=1",
    "pretrain.pairs_per_scene=3",
    "pretrain.net.hidden=16",
    "pretrain.net.channels=[8,8,8]",
    "pretrain.net.desc_dim=8",
    "pretrain.eval.scenes=1",
    "pretrain.eval.column_pairs=3",
    "pretrain.eval.goals_per_scene=2",
    "pretrain.progress=false",
    "pretrain.warmup=2",
    "logger=none",
]


def _cfg(out_dir, *overrides, small=True):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "pretrain",
            overrides=[
                "+experiment=localizer",
                f"pretrain.out_dir={out_dir}",
                *(SMALL if small else []),
                *overrides,
            ],
        )
    cfg.paths.output_dir = str(out_dir)
    return cfg


def _train(out_dir, *overrides):
    with torch.random.fork_rng(devices=[]):
        torch.set_num_threads(1)
        return train_localizer(_cfg(out_dir, *overrides), "cmd x")


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    out = tmp_path_factory.mktemp("loc") / "net"
    return out, _train(out, "pretrain.steps=3")


def test_import_ignav_localize_stays_torch_free():
    code = "import sys, ignav.localize; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_column_batches_are_a_pure_function_of_seed_and_step():
    spec = ColumnPairSpec()
    a, b = (column_batch(spec, 0, 5, (0, 100000), 1, 3) for _ in range(2))
    c = column_batch(spec, 0, 6, (0, 100000), 1, 3)
    for key in ("goal_rgb", "rgb", "goal_depth", "depth", "match", "pose"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert not np.array_equal(a.rgb, c.rgb)
    assert a.goal_rgb.shape == (3, 128, 128, 3) and a.match.shape == (3, 128)


def test_column_correspondences_are_the_same_surface_point():
    spec = ColumnPairSpec()
    batch = column_batch(spec, 1, 0, (0, 100000), 2, 6)
    assert (batch.match >= 0).sum() > 100
    for i in range(len(batch)):
        pg = surface_points(batch.goal_depth[i], *batch.goal_pose[i], 90.0, 128, inset=0.0)
        pv = surface_points(batch.depth[i], *batch.pose[i], 90.0, 128, inset=0.0)
        g = np.nonzero(batch.match[i] >= 0)[0]
        d = np.hypot(*(pg[g] - pv[batch.match[i][g]]).T)
        assert (d <= spec.match_m + 1e-9).all()


def test_a_view_stepped_back_matches_the_goal_centre_to_its_centre():
    scene, nav = load_scene(f"gridhouse/{SCENE}")
    renderer = Renderer(scene)
    rng = np.random.default_rng(2)
    cells = nav.standable_points()
    for _ in range(2000):
        gx, gy = cells[rng.integers(len(cells))]
        gh = rng.uniform(-math.pi, math.pi)
        x, y = gx - 1.0 * math.cos(gh), gy - 1.0 * math.sin(gh)
        goal = horizon_depth(renderer.render_depth(gx, gy, gh))
        view = horizon_depth(renderer.render_depth(x, y, gh))
        if not nav.is_free(x, y) or abs(view[64] - goal[64] - 1.0) > 0.05:
            continue
        match = column_matches(goal, (gx, gy, gh), view, (x, y, gh), 90.0)
        assert abs(match[64] - 64) <= 1 and abs(match[63] - 63) <= 1
        # the goal's columns all lie inside the narrower part of the view that sees its walls
        m = match[match >= 0]
        assert len(m) > 40 and m.min() > 0 and m.max() < 127
        return
    pytest.fail("no clear pose found")


def test_column_net_keeps_every_column_and_gives_unit_descriptors():
    net = ColumnNet(ColumnNetConfig(desc_dim=12))
    x = torch.from_numpy(np.random.default_rng(0).integers(0, 255, (2, 128, 128, 3), np.uint8))
    depth, scale, desc = net(x)
    assert depth.shape == scale.shape == (2, 128) and desc.shape == (2, 128, 12)
    assert torch.allclose(desc.norm(dim=-1), torch.ones(2, 128), atol=1e-5)


def test_column_net_pools_rows_as_adaptive_average_pooling_does_bitwise():
    """The forward pass averages row pairs itself (faster); it must give what the shipped weights
    were trained and measured with, `adaptive_avg_pool2d` on the permuted image."""
    net = ColumnNet(ColumnNetConfig(channels=(4, 8, 8), hidden=16, desc_dim=8)).eval()
    x = torch.from_numpy(np.random.default_rng(1).integers(0, 255, (3, 128, 128, 3), np.uint8))
    ref = x.permute(0, 3, 1, 2).float() * (1.0 / 255.0) - 0.5
    ref = torch.nn.functional.adaptive_avg_pool2d(ref, (64, 128))
    pooled = net.pool(x)
    assert pooled.shape == ref.shape and torch.equal(pooled, ref)
    floats = x.float()
    net.pool(floats)
    assert torch.equal(floats, x.float())  # a float input is left as it was


def test_column_net_fuses_a_convolution_with_its_relu_bitwise():
    """Inference runs each convolution through oneDNN with its ReLU fused: the same numbers as
    the layer and then a ReLU."""
    from ignav.models.column_net import _conv

    torch.manual_seed(0)
    layer = torch.nn.Conv2d(4, 8, 3, stride=(2, 1), padding=1)
    x = torch.randn(3, 4, 32, 128).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        fused = _conv(x, layer.weight, layer.bias, layer.stride, layer.padding)
        assert torch.equal(fused, torch.relu(layer(x)))


@pytest.mark.parametrize("size", [128, 64])
def test_column_net_inference_is_the_training_pass_up_to_rounding(size):
    """Without gradients `ColumnNet` takes its inference path (the image's scaling folded into
    the first layer, the fold and column layers as 2-D convolutions on channels-last tensors):
    the same function, so the training pass's outputs up to float rounding. A float image is
    left as it was."""
    torch.manual_seed(0)
    cfg = ColumnNetConfig(image_size=size, channels=(4, 8, 8), hidden=16, desc_dim=8)
    net = ColumnNet(cfg).eval()
    x = torch.from_numpy(np.random.default_rng(1).integers(0, 255, (5, size, 128, 3), np.uint8))
    floats = x.float()
    with torch.inference_mode():
        fast = net(x)
        assert all(torch.equal(a, b) for a, b in zip(fast, net(floats), strict=True))
    assert torch.equal(floats, x.float())
    with torch.enable_grad():
        plain = net(x)
    assert plain[0].requires_grad and not fast[0].requires_grad
    for a, b in zip(fast, plain, strict=True):
        assert a.shape == b.shape
        torch.testing.assert_close(a, b.detach(), rtol=0, atol=1e-5)
        assert not torch.equal(a, b.detach()) or a.abs().max() == 0  # two paths, not one
    # its layers are prepared once per shape; a parameter changed in place (training, loading)
    # prepares them again, and the network still copies (nothing of the cache lives on it)
    with torch.no_grad():
        net.fold.weight.mul_(-1.0)
    with torch.inference_mode():
        again = net(x)
    with torch.enable_grad():
        plain = net(x)
    for a, b in zip(again, plain, strict=True):
        torch.testing.assert_close(a, b.detach(), rtol=0, atol=1e-5)
    assert not torch.allclose(again[0], fast[0], atol=1e-3)
    copy.deepcopy(net)


def test_the_learned_network_gives_the_same_numbers_in_any_batch():
    """`LearnedConfig.batch` (images through the network at once) only changes the speed."""
    loc = build_localizer("learned")
    images = np.random.default_rng(3).integers(0, 255, (19, 128, 128, 3), np.uint8)
    ref = LearnedLocalizer(camera=loc.camera, config=LearnedConfig(batch=256), net=loc.net)
    assert loc.config.batch == 8
    for a, b in zip(loc.network(images), ref.network(images), strict=True):
        assert a.shape == b.shape and np.array_equal(a, b)


def test_threads_spread_the_network_and_the_fit_with_the_same_answers():
    """`LearnedConfig.threads` splits the network's batches and the fit's pairs over threads
    (`geometric.fit_batch(..., threads)`): the same statistics, bitwise."""
    base = build_localizer("learned", batch=2)
    two = LearnedLocalizer(
        camera=base.camera, config=LearnedConfig(batch=2, threads=2), net=base.net
    )
    pairs = _bench_pairs()
    a = base.statistics(pairs.goal_rgb[:9], pairs.rgb[:9])
    b = two.statistics(pairs.goal_rgb[:9], pairs.rgb[:9])
    assert (a[:, 0] >= 6).sum() >= 3  # pairs with a fix among them
    np.testing.assert_array_equal(a, b)
    with pytest.raises(IgnavError, match=r"localizer\.threads must be an integer >= 1, got 0"):
        LearnedConfig(threads=0)


def test_the_speed_only_settings_leave_the_cache_key_alone():
    """Batch and threads give the same answers (above), so the goal-estimate caches and the
    checkpoints trained on them keep their key; a setting that changes answers changes it."""
    from ignav.localize.cache import localizer_settings, settings_key

    base = build_localizer("learned")

    def key(**overrides):
        cfg = LearnedConfig(**overrides)
        return settings_key(localizer_settings(LearnedLocalizer(base.camera, cfg, net=base.net)))

    assert key(batch=64, threads=2) == key() == settings_key(localizer_settings(base))
    assert key(match_max=0.1) != key()
    assert "batch" not in localizer_settings(base)["config"]


def _bench_pairs():
    from ignav.bench.localize import _pairs

    return _pairs(1)


def test_the_learned_network_runs_in_bfloat16_on_request():
    net = ColumnNet(ColumnNetConfig(channels=(4, 8, 8), hidden=16, desc_dim=8)).eval()
    cam, rng = Camera(), np.random.default_rng(2)
    images = rng.integers(0, 255, (2, 128, 128, 3), np.uint8)
    outs = []
    for precision in ("float32", "bfloat16"):
        loc = LearnedLocalizer(camera=cam, config=LearnedConfig(precision=precision), net=net)
        outs.append(loc.network(images))
    for a, b in zip(*outs, strict=True):
        assert a.dtype == b.dtype == np.float32 and a.shape == b.shape
        assert not np.array_equal(a, b) and np.allclose(a, b, atol=0.1)
    with pytest.raises(IgnavError, match=r"localizer\.precision must be one of float32, bfloat16"):
        LearnedConfig(precision="float16")


def test_the_fit_on_true_depth_finds_a_stepped_back_goal_straight_ahead():
    """The learned analysis (`analyses`) carries depth and descriptors into the geometric fit:
    with the renderer's depth and colour-per-column descriptors it finds the goal 1.5 m ahead."""
    scene, nav = load_scene(f"gridhouse/{SCENE}")
    renderer, cam = Renderer(scene), Camera()
    cfg = LearnedConfig(match_max=0.05, verify_max=0.05)
    rng = np.random.default_rng(4)
    cells = nav.standable_points()
    for _ in range(3000):
        gx, gy = cells[rng.integers(len(cells))]
        gh = rng.uniform(-math.pi, math.pi)
        x, y = gx - 1.5 * math.cos(gh), gy - 1.5 * math.sin(gh)
        g_rgb, g_depth = renderer.render_rgbd(gx, gy, gh)
        v_rgb, v_depth = renderer.render_rgbd(x, y, gh)
        if not nav.is_free(x, y) or abs(v_depth[63, 64] - g_depth[63, 64] - 1.5) > 0.05:
            continue
        images = np.stack([g_rgb, v_rgb])
        log_depth = np.log(np.stack([horizon_depth(g_depth), horizon_depth(v_depth)]))
        desc = images[:, 50:64].mean(1) / 255.0  # the wall's colour just above the horizon
        g, v = analyses(log_depth, desc, images, cam, cfg)
        est = estimate_from_stats(fit_batch([g], [v], cam, cfg), cfg, cam.width)
        assert abs(math.degrees(est.bearing[0])) < 5.0
        assert est.range[0] == pytest.approx(1.5, rel=0.05)
        return
    pytest.fail("no clear pose found")


def test_training_writes_weights_the_localiser_loads(weights):
    out, manifest = weights
    for name in ("model.safetensors", "config.json", "manifest.json"):
        assert (out / name).is_file()
    assert json.loads((out / "manifest.json").read_text()) == json.loads(json.dumps(manifest))
    assert manifest["camera"] == {
        "width": 128,
        "height": 128,
        "hfov_deg": 90.0,
        "camera_height": 1.25,
    }
    assert manifest["steps"] == 3 and len(manifest["first_losses"]) == 3
    m = manifest["heldout_metrics"]
    assert 0 <= m["match_top1"] <= 1 and m["column_pairs"] == 3 and m["localize_pairs"] == 6
    loc = build_localizer("learned", weights=str(out))
    rgb = np.random.default_rng(0).integers(0, 255, (3, 128, 128, 3), np.uint8)
    goal = np.repeat(rgb[:1], 3, 0)
    a, b = loc.estimate(goal, rgb), loc.estimate(goal, rgb)
    one = [loc.estimate(goal[i : i + 1], rgb[i : i + 1]) for i in range(3)]
    for key in ("in_view", "bearing", "range", "confidence"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        np.testing.assert_allclose(
            getattr(a, key), np.concatenate([getattr(o, key) for o in one]), atol=1e-9
        )
    assert len(a) == 3 and len(STATS) == 11


def test_an_interrupted_training_resumes_to_the_same_weights_and_a_rerun_is_a_no_op(tmp_path):
    from safetensors.torch import load_file

    straight = _train(tmp_path / "a", "pretrain.steps=4", "pretrain.ckpt_every=2")
    _train(tmp_path / "b", "pretrain.steps=2", "pretrain.ckpt_every=2")
    (tmp_path / "b" / "manifest.json").unlink()  # as if it stopped right after the checkpoint
    resumed = _train(tmp_path / "b", "pretrain.steps=4", "pretrain.ckpt_every=2")
    assert resumed["first_losses"] == straight["first_losses"]
    wa, wb = (load_file(str(tmp_path / d / "model.safetensors")) for d in "ab")
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()}
    again = _train(tmp_path / "a", "pretrain.steps=4", "pretrain.ckpt_every=2")
    assert again is None
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "a").iterdir()} == before


def test_the_experiment_passes_its_schema_and_every_schema_key_exists(tmp_path):
    cfg = _cfg(tmp_path / "x", small=False)
    validate(cfg, SCHEMAS["pretrain_localizer"])
    assert missing_keys(cfg, SCHEMAS["pretrain_localizer"]) == []
    with pytest.raises(IgnavError, match=r"pretrain\.temperature=0 is not valid"):
        validate(_cfg(tmp_path / "x", "pretrain.temperature=0"), SCHEMAS["pretrain_localizer"])


def test_a_missing_or_other_camera_weights_dir_is_refused(weights, tmp_path):
    with pytest.raises(
        IgnavError, match=r"holds no model\.safetensors, config\.json, manifest\.json"
    ):
        build_localizer("learned", weights=str(tmp_path / "nothing"))
    other = tmp_path / "other"
    shutil.copytree(weights[0], other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["camera"]["hfov_deg"] = 70.0
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(IgnavError, match="were trained for the camera"):
        build_localizer("learned", weights=str(other))
    with pytest.raises(IgnavError, match="did you mean 'weights'"):
        build_localizer("learned", weigths="x")
    with pytest.raises(IgnavError, match=r"localizer\.proposal_stride must be an integer >= 1"):
        build_localizer("learned", proposal_stride=0)
    with pytest.raises(IgnavError, match=r"localizer\.depth_scale_max must be a number > 0"):
        build_localizer("learned", depth_scale_max=0)


def _app(tmp_path, *args):
    return run_app(
        "ignav.analysis.localize", "data=smoke", "views_per_goal=1", "choose_views_per_goal=1",
        "progress=false", "localizer=learned", *args, cwd=tmp_path,
        env={"IGNAV_ROOT": str(tmp_path)},
    )  # fmt: skip


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("localizer.weights=/nonexistent/net",), "localizer.weights=/nonexistent/net: "),
        (("sim.hfov_deg=70",), "localizer.weights=ignav:localizers/column_net_gridhouse were "),
    ],
)
def test_the_benchmark_refuses_bad_weights_in_one_line_and_writes_nothing(tmp_path, args, message):
    proc = _app(tmp_path, *args)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), proc.stderr[-2000:]
    runs = tmp_path / "outputs" / "localize" / "runs"
    assert not runs.exists() or not any(runs.iterdir())


def test_the_shipped_localiser_is_small_has_a_manifest_and_loads():
    manifest = json.loads((SHIPPED / "manifest.json").read_text())
    assert sum(p.stat().st_size for p in SHIPPED.iterdir()) <= 5 * 2**20
    assert manifest["command"].startswith("python -m ignav.pretrain +experiment=localizer")
    assert manifest["scenes"]["train_range"][1] <= 100000  # train-split scenes only
    assert manifest["camera"] == {
        "width": 128,
        "height": 128,
        "hfov_deg": 90.0,
        "camera_height": 1.25,
    }
    loc = build_localizer("learned")
    rgb = np.random.default_rng(0).integers(0, 255, (2, 128, 128, 3), np.uint8)
    est = loc.estimate(rgb, rgb[::-1])
    assert len(est) == 2 and np.isfinite(est.in_view).all()


def test_the_benchmark_times_the_learned_localiser(capsys):
    from ignav.bench.__main__ import main

    with torch.random.fork_rng(devices=[]):
        assert main(["localize", "--quick", "--json", "--localizer", "learned"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["localizer"] == "learned" and result["pairs"] == 72 and result["pairs_per_s"] > 0
    assert result["batch"] == 32 and result["threads"] == 1 and result["pairs_per_s_cpu"] > 0
    with torch.random.fork_rng(devices=[]):
        assert (
            main(["localize", "--quick", "--json", "--localizer", "learned", "--threads", "2"]) == 0
        )
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["threads"] == 2
    with pytest.raises(SystemExit):
        main(["sim", "--localizer", "learned"])
    with pytest.raises(SystemExit):
        main(["sim", "--threads", "2"])
    with pytest.raises(SystemExit):
        main(["sim", "--batch", "64"])


def test_the_benchmark_takes_a_batch_size_and_refuses_a_bad_one(capsys):
    from ignav.bench.__main__ import main

    assert main(["localize", "--quick", "--json", "--batch", "64"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["localizer"] == "geometric" and result["batch"] == 64
    with pytest.raises(SystemExit) as exit_info:
        main(["localize", "--quick", "--batch", "0"])
    assert exit_info.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert lines == ["error: --batch must be an integer >= 1, got 0"]
    with pytest.raises(SystemExit) as exit_info:
        main(["localize", "--quick", "--threads", "2"])
    assert exit_info.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert lines == ["error: --threads applies to --localizer learned only, not geometric"]


@pytest.mark.slow
def test_the_manifest_command_reproduces_the_start_of_the_shipped_training(tmp_path):
    manifest = json.loads((SHIPPED / "manifest.json").read_text())
    argv = shlex.split(manifest["command"])
    assert argv[:3] == ["python", "-m", "ignav.pretrain"]
    n = 3
    # Progress, where it writes and Hydra's run directory do not change what is trained.
    skip = ("pretrain.progress", "pretrain.out_dir", "hydra.", "+experiment=")
    overrides = [a for a in argv[3:] if not a.startswith(skip)]
    cfg = _cfg(
        tmp_path / "re", *overrides, f"pretrain.steps={n}", "pretrain.eval.scenes=1",
        "pretrain.eval.column_pairs=2", "pretrain.eval.goals_per_scene=1",
        "pretrain.progress=false", "logger=none", small=False,
    )  # fmt: skip
    torch.set_num_threads(1)
    rebuilt = train_localizer(cfg, "rebuild")
    assert rebuilt["first_losses"] == pytest.approx(manifest["first_losses"][:n], rel=1e-4)
