"""The camera-only stop detector: its pairs and labels, held-out figures on a hand-made case, the
training app (weights the rollout loads, resume equivalence, refusals) and `eval.stop=detector`."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from app_runner import run_app
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import ignav.models.stop_trainer as trainer
from ignav.data.pairs import _standable
from ignav.data.stop_pairs import (
    LOOKALIKE_GRID,
    StopPairConfig,
    StopPairs,
    render_stop_pairs,
    stop_labels,
)
from ignav.errors import IgnavError
from ignav.models.stop_detector import build_detector, load_detector, save_detector
from ignav.sim.agent import HEADINGS, NUM_HEADINGS
from ignav.sim.experts import StopRegion
from ignav.sim.lookalike import descriptor, render_scene_views
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import make_scene

ROOT = Path(__file__).parents[1]
CONF = str(ROOT / "conf")
SMALL = [
    "detector.pairs.goals_per_scene=2",
    "detector.pairs.near=6",
    "detector.pairs.far=2",
    "detector.pairs.behind=1",
    "detector.pairs.room=1",
    "detector.pairs.scenes_per_chunk=1",
    "detector.batch_size=4",
    "detector.eval.scenes=1",
    "detector.progress=false",
    "detector.warmup=2",
    "detector.ckpt_every=2",
    "sim.width=32",
    "sim.height=32",
    "encoder=fused_cnn",
    "encoder.layers=[[8,4,4],[8,3,2]]",
    "encoder.dim=16",
    "encoder.image_size=32",
    "detector.hidden=8",
    "logger=none",
]
ARCH = {"layers": [[8, 4, 4], [8, 3, 2]], "dim": 16, "image_size": 32, "hidden": 8}


def _cfg(out_dir, *overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "stop_detector", overrides=[f"detector.out_dir={out_dir}", *SMALL, *overrides]
        )
    cfg.paths.output_dir = str(out_dir)
    return cfg


def _pairs(distance, dheading) -> StopPairs:
    n = len(distance)
    img = np.zeros((n, 4, 4, 3), np.uint8)
    return StopPairs(
        img, img[:1], np.zeros(n, np.int64), np.array(distance, np.float32),
        np.array(dheading, np.float32),
    )  # fmt: skip


def test_labels_are_the_stop_region_strict_in_distance_inclusive_in_angle():
    pairs = _pairs([0.5, 0.75, 0.2, 0.74, 0.0, 3.0], [30.0, 0.0, 31.0, 29.9, 180.0, 0.0])
    assert stop_labels(pairs, StopRegion()).tolist() == [True, False, False, True, False, False]
    wide = StopRegion(radius=1.0, angle_deg=180.0)
    assert stop_labels(pairs, wide).tolist() == [True, True, True, True, True, False]


def test_scene_pairs_are_deterministic_and_labelled_from_the_scene():
    cfg = StopPairConfig(goals_per_scene=2, near=10, behind=4, room=2, far=3, image_size=32)
    a, b = render_stop_pairs(5, cfg, 1), render_stop_pairs(5, cfg, 1)
    assert len(a) == cfg.per_scene == 38 and a.obs.shape == (38, 32, 32, 3)
    assert a.goals.shape == (2, 32, 32, 3) and sorted(set(a.goal_index.tolist())) == [0, 1]
    for name in ("obs", "goals", "goal_index", "distance", "dheading_deg"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(render_stop_pairs(5, cfg, 2).distance, a.distance)
    assert np.isfinite(a.distance).all() and (a.distance >= 0).all()
    # Headings are the agent's 12: differences are multiples of 30 degrees in [0, 180].
    assert np.allclose(a.dheading_deg / 30, np.round(a.dheading_deg / 30), atol=1e-3)
    assert a.dheading_deg.min() >= 0 and a.dheading_deg.max() <= 180 + 1e-3
    # Near views lie within near_radius of the goal (Euclidean <= geodesic), far ones anywhere:
    # each goal's first `near` views are near.
    per_goal = cfg.near + cfg.behind + cfg.room + cfg.far
    near = np.concatenate([np.arange(g * per_goal, g * per_goal + cfg.near) for g in range(2)])
    assert (a.distance[near] < 6 * cfg.near_radius).all()
    # Views on the way in face within one turn of the goal heading, and lie behind the goal.
    first = cfg.near + np.arange(2)[:, None] * per_goal
    behind = (first + np.arange(cfg.behind)[None, :]).ravel()
    assert (a.dheading_deg[behind] <= 30 + 1e-3).all() and a.distance[behind].max() > 1.0
    joined = StopPairs.concat([a, b])
    assert joined.goal_index.tolist() == a.goal_index.tolist() + (a.goal_index + 2).tolist()
    with pytest.raises(IgnavError, match="goals_per_scene must be >= 1"):
        StopPairConfig(goals_per_scene=0)
    with pytest.raises(IgnavError, match=r"behind_range=.*0 <= lo < hi"):
        StopPairConfig(behind_range=(3.0, 1.0))


def test_lookalike_views_are_far_distinct_places_most_like_the_goal_and_leave_the_rest_alone():
    cfg = StopPairConfig(goals_per_scene=2, near=4, behind=2, room=2, far=2, image_size=32)
    plain, hard = render_stop_pairs(5, cfg, 1), render_stop_pairs(5, replace(cfg, lookalike=3), 1)
    n, m = cfg.per_scene // 2, replace(cfg, lookalike=3).per_scene // 2
    assert len(hard) == 2 * m and m == n + 3
    for name in ("obs", "distance", "dheading_deg"):  # the drawn views do not change
        got = getattr(hard, name).reshape(2, m, -1)[:, :n]
        assert np.array_equal(got, getattr(plain, name).reshape(2, n, -1)), name
    extra = hard.distance.reshape(2, m)[:, n:]
    assert (extra >= LOOKALIKE_GRID.far).all()  # hard negatives: never inside the region
    # goal 0's are its scene's closest far grid views to the goal image, best first (its pose is
    # the pairs' first draw)
    scene = make_scene(5)
    nav = NavGrid(scene)
    rng = np.random.default_rng([1, 5])
    cells = _standable(nav)
    gx, gy = cells[rng.integers(len(cells))]
    gk = int(rng.integers(NUM_HEADINGS))
    small = Renderer(scene, 32, 32, cfg.hfov_deg, camera_height=cfg.camera_height)
    goal = descriptor(small.render(gx, gy, HEADINGS[gk]), LOOKALIKE_GRID.side)
    assert np.allclose(goal, descriptor(hard.goals[0], LOOKALIKE_GRID.side))  # the same goal
    views = render_scene_views(scene, nav, LOOKALIKE_GRID)
    d = np.abs(views.desc.astype(np.float32) - goal).mean(axis=2).min(axis=1)
    geo = nav.distance_field((gx, gy)).distances(views.xy)
    best3 = np.sort(d[np.isfinite(geo) & (geo >= LOOKALIKE_GRID.far)])[:3]
    got = [np.abs(descriptor(o, LOOKALIKE_GRID.side) - goal).mean() for o in hard.obs[n:m]]
    assert np.allclose(got, best3, atol=0.6)  # up to the grid descriptors' uint8 rounding
    with pytest.raises(IgnavError, match="lookalike=-1"):
        StopPairConfig(lookalike=-1)


def test_heldout_metrics_on_a_hand_computed_case():
    pairs = _pairs([0.5, 0.9, 0.6, 5.0], [0.0, 90.0, 0.0, 0.0])  # labels 1, 0, 1, 0
    m = trainer.heldout_metrics(np.array([0.9, 0.6, 0.4, 0.1]), pairs, StopRegion(), 1.0)
    assert (m["pairs"], m["positives"]) == (4.0, 2.0)
    assert m["precision@0.5"] == 0.5 and m["recall@0.5"] == 0.5 and m["f1@0.5"] == 0.5
    assert m["success_precision@0.5"] == 1.0  # both firings are within 1 m
    assert m["far_false_alarm@0.5"] == 0.0 and m["far_false_alarm@0.3"] == 0.0
    assert m["recall@0.3"] == 1.0 and m["precision@0.3"] == pytest.approx(2 / 3)
    assert m["precision@0.9"] == 1.0 and m["recall@0.9"] == 0.5
    assert m["average_precision"] == pytest.approx((1 + 2 / 3) / 2)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("sd") / "det"
    with torch.random.fork_rng(devices=[]):
        torch.set_num_threads(1)
        manifest = trainer.train_detector(_cfg(out, "detector.steps=4"), "cmd x")
    return out, manifest


def test_training_writes_a_detector_the_rollout_loads(trained):
    out, manifest = trained
    assert (out / "detector.pt").is_file() and (out / "checkpoint.pt").is_file()
    assert json.loads((out / "manifest.json").read_text()) == manifest
    assert manifest["command"] == "cmd x" and manifest["steps"] == 4
    assert manifest["arch"] == ARCH and manifest["region"] == {"radius": 0.75, "angle_deg": 30.0}
    lo, hi = manifest["scenes"]["train_range"]
    assert all(lo <= s < hi < 100000 + 1 for s in manifest["scenes"]["train_seen"])
    assert manifest["scenes"]["heldout_val"] == [100000]
    assert manifest["heldout_metrics"]["pairs"] == 2 * (6 + 1 + 1 + 2)  # one scene
    detector, _ = load_detector(out)
    fresh = build_detector(ARCH)
    state, trained_state = fresh.state_dict(), detector.state_dict()
    assert any(not torch.equal(state[k], trained_state[k]) for k in state)  # it trained
    assert not any(p.requires_grad for p in detector.parameters())
    x = torch.randint(0, 255, (3, 32, 32, 3), dtype=torch.uint8)
    p = detector.prob(x, x.flip(0))
    assert p.shape == (3,) and ((p > 0) & (p < 1)).all()
    files = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    with pytest.raises(
        IgnavError,
        match=r"already holds a trained stop detector \(4 steps\); "
        r"choose a fresh detector\.out_dir=<dir>, or raise detector\.steps",
    ):
        trainer.train_detector(_cfg(out, "detector.steps=3"), "fewer")
    assert trainer.train_detector(_cfg(out, "detector.steps=4"), "again") is None  # a no-op
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == files  # neither changed anything on disk


@pytest.mark.slow
def test_interrupted_training_resumes_to_the_same_detector(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    full = trainer.train_detector(_cfg(tmp_path / "a", "detector.steps=6"), "a")
    real, calls = trainer.ChunkedPairs.batch, {"n": 0}

    def dies_after_four(self, step, region):
        if calls["n"] == 4:
            raise KeyboardInterrupt  # as if the process were stopped after step 4
        calls["n"] += 1
        return real(self, step, region)

    cfg = _cfg(tmp_path / "b", "detector.steps=6")
    monkeypatch.setattr(trainer.ChunkedPairs, "batch", dies_after_four)
    with pytest.raises(KeyboardInterrupt):
        trainer.train_detector(cfg, "b")
    assert torch.load(tmp_path / "b/checkpoint.pt", weights_only=False)["step"] == 4
    assert not (tmp_path / "b/detector.pt").exists()
    with pytest.raises(IgnavError, match="another config"):
        trainer.train_detector(_cfg(tmp_path / "b", "detector.steps=6", "detector.lr=0.01"), "b")
    monkeypatch.setattr(trainer.ChunkedPairs, "batch", real)
    resumed = trainer.train_detector(cfg, "b")
    a, _ = load_detector(tmp_path / "a")
    b, _ = load_detector(tmp_path / "b")
    assert all(torch.equal(v, b.state_dict()[k]) for k, v in a.state_dict().items())
    assert resumed["heldout_metrics"] == full["heldout_metrics"]
    # A finished 4-step run raised to 6 steps goes on to the 6-step detector.
    trainer.train_detector(_cfg(tmp_path / "c", "detector.steps=4"), "c")
    with pytest.raises(IgnavError, match=r"already holds a trained stop detector \(4 steps\)"):
        trainer.train_detector(_cfg(tmp_path / "c", "detector.steps=3"), "c")
    extended = trainer.train_detector(_cfg(tmp_path / "c", "detector.steps=6"), "c")
    c, _ = load_detector(tmp_path / "c")
    assert all(torch.equal(v, c.state_dict()[k]) for k, v in a.state_dict().items())
    assert extended["heldout_metrics"] == full["heldout_metrics"] and extended["steps"] == 6
    assert [(r["command"], r["from_step"], r["steps"]) for r in extended["runs"]] == [
        ("c", 0, 4), ("c", 4, 6),
    ]  # fmt: skip
    assert [(r["from_step"], r["steps"]) for r in resumed["runs"]] == [(0, 6), (4, 6)]
    # A checkpoint past the steps asked for (an interrupted continuation) is refused, not cut.
    state = torch.load(tmp_path / "c/checkpoint.pt", weights_only=False)
    (tmp_path / "c/manifest.json").unlink()
    torch.save({**state, "step": 8}, tmp_path / "c/checkpoint.pt")
    with pytest.raises(IgnavError, match=r"at step 8, past detector\.steps=6; ask for at least"):
        trainer.train_detector(_cfg(tmp_path / "c", "detector.steps=6"), "c")


def test_the_fingerprint_of_a_run_without_lookalike_views_is_as_before_the_option(tmp_path):
    # runs trained before `pairs.lookalike` existed are continued, not refused as changed
    plain = trainer._fingerprint(_cfg(tmp_path / "a"))
    assert "lookalike" not in plain["detector"]["pairs"]
    hard = trainer._fingerprint(_cfg(tmp_path / "a", "detector.pairs.lookalike=4"))
    assert hard["detector"]["pairs"]["lookalike"] == 4


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("detector.pairs.lookalike=-2", "lookalike=-2"),
        ("detector.train_scenes.seed_start=150000", "never uses val/test scenes"),
        ("detector.steps=0", "must be >= 1"),
        ("detector.region.radius=0", "radius=0.0 must be > 0"),
        ("encoder.trainable=false", "set encoder.trainable=true"),
    ],
)
def test_bad_settings_are_refused(tmp_path, override, message):
    with pytest.raises(IgnavError, match=message):
        trainer.train_detector(_cfg(tmp_path / "x", override), "x")
    assert not (tmp_path / "x").exists()


def test_cli_refusal_is_one_line_and_leaves_no_out_dir(tmp_path):
    out = run_app(
        "ignav.stop_detector", f"detector.out_dir={tmp_path}/o", *SMALL,
        "detector.train_scenes.seed_start=200000", f"hydra.run.dir={tmp_path}/run", cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "train split" in lines[0] and lines[0].startswith("error:")
    assert not (tmp_path / "o").exists()


def test_the_default_config_composes():
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("stop_detector")
    cfg.paths.output_dir = "unused"
    OmegaConf.to_container(cfg, resolve=True)
    assert cfg.encoder.name == "fused_cnn_gridhouse" and cfg.encoder.trainable
    assert trainer.region_of(cfg) == StopRegion()


def test_unreadable_or_missing_detectors_are_one_error(tmp_path):
    with pytest.raises(IgnavError, match=r"needs eval\.stop_detector\.path=<dir>"):
        load_detector(None)
    with pytest.raises(IgnavError, match=r"no detector\.pt \+ manifest\.json there"):
        load_detector(tmp_path)
    save_detector(build_detector(ARCH), tmp_path / "d", {})
    (tmp_path / "d/manifest.json").write_text('{"arch": {"layers": [[8, 4, 4]]}}')
    with pytest.raises(IgnavError, match="unreadable stop detector"):
        load_detector(tmp_path / "d")


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_rerunning_a_trained_detector_is_a_no_op_that_says_so(trained, tmp_path):
    out, _ = trained
    before = _files(out)
    args = (f"detector.out_dir={out}", *SMALL, "detector.steps=4")
    proc = run_app("ignav.stop_detector", *args, f"hydra.run.dir={tmp_path}/run", cwd=ROOT)
    assert proc.returncode == 0 and proc.stderr.strip() == "", proc.stderr
    assert proc.stdout.strip().splitlines() == [
        f"ignav.stop_detector: {out} already holds this trained stop detector (4 steps); "
        "nothing to do"
    ]
    assert _files(out) == before


def test_a_bad_learning_rate_is_one_line_and_leaves_nothing(tmp_path):
    (tmp_path / "root").mkdir()
    proc = run_app(
        "ignav.stop_detector", f"paths.root_dir={tmp_path}/root", "detector.lr=abc", cwd=tmp_path
    )
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith("error: detector.lr=abc is not valid (the head's learning rate)")
    assert list(tmp_path.rglob("*")) == [tmp_path / "root"]  # no run folder, no out_dir


def test_the_fingerprint_holds_paths_under_the_root_relative(tmp_path):
    def fingerprint(root, legacy=False):
        weights = f"encoder.weights={root}/cnn"
        return trainer._fingerprint(_cfg(tmp_path, f"paths.root_dir={root}", weights), legacy)

    assert fingerprint(tmp_path / "a") == fingerprint(tmp_path / "b")
    assert fingerprint(tmp_path / "a")["encoder"]["weights"] == "<root>/cnn"
    assert fingerprint(tmp_path / "a", legacy=True)["encoder"]["weights"] == f"{tmp_path}/a/cnn"
    assert trainer._fingerprint(_cfg(tmp_path)) == trainer._fingerprint(_cfg(tmp_path), True)
