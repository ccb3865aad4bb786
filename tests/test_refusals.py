"""A refused command leaves nothing behind: each case runs the app in this process and checks the
one `error:` line, exit status 2, and that the data root and run folders are byte for byte as
before (a new run folder counts as a change)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from app_runner import AppResult, run_app
from collect_fixtures import collect_cfg
from hydra import compose, initialize_config_dir

import ignav.train  # (registers the run-dir resolver; a test patches its run)
from ignav.errors import IgnavError

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
EPISODES = ROOT / "tests" / "sim" / "data" / "episodes_format0.json.gz"


def _run(module: str, cwd: Path, *args: str) -> AppResult:
    return run_app(module, *args, cwd=cwd, env={"WANDB_MODE": "offline"})


def _refused(proc: AppResult, message: str) -> str:
    """The one `error:` line (exit status 2) that starts with `message`."""
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), proc.stderr[-3000:]
    return lines[0]


def _snapshot(*folders: Path) -> dict[str, bytes | None]:
    """Every file's bytes and every folder (None) under `folders`."""
    return {
        str(p): None if p.is_dir() else p.read_bytes()
        for folder in folders
        for p in sorted(folder.rglob("*"))
    }


@pytest.fixture(scope="module")
def trained_run(tiny_data_dir, tmp_path_factory) -> Path:
    """A one-epoch smoke run of `python -m ignav.train` (its run folder)."""
    root = tmp_path_factory.mktemp("trained")
    proc = _run(
        "ignav.train", root, "+experiment=smoke", "logger=none", f"paths.root_dir={root}",
        f"paths.data_dir={tiny_data_dir.parent}", "build_data=false", "trainer.max_epochs=1",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = (root / "outputs" / "train" / "runs").iterdir()
    return run


# ---------------------------------------------------------------------------- train
@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (("model.policy.n_heads=3",), "d_model=32 must be divisible by n_heads=3"),
        (("model.policy.d_model=64", "init_weights=RUN"), "init_weights="),  # another model's
    ],
    ids=["n_heads", "init_weights"],
)
def test_a_refused_training_leaves_no_run_folder(
    tiny_data_dir, trained_run, tmp_path, bad, message
):
    bad = [b.replace("RUN", str(trained_run)) for b in bad]
    before = _snapshot(tiny_data_dir, trained_run)
    proc = _run(
        "ignav.train", tmp_path, "+experiment=smoke", "logger=none", f"paths.root_dir={tmp_path}",
        f"paths.data_dir={tiny_data_dir.parent}", *bad,
    )  # fmt: skip
    _refused(proc, message)
    assert list(tmp_path.iterdir()) == []  # no outputs/train/runs/<stamp>/
    assert _snapshot(tiny_data_dir, trained_run) == before


@pytest.mark.parametrize(
    ("change", "ckpt"),
    [("+experiment=smoke", ""), ("model=gru", "/checkpoints/last.ckpt")],
    ids=["run", "last.ckpt"],
)
def test_a_refused_resume_leaves_the_run_as_it_was(
    tiny_data_dir, trained_run, tmp_path, change, ckpt
):
    before = _snapshot(tiny_data_dir, trained_run.parents[2])
    proc = _run(
        "ignav.train", tmp_path, change, f"ckpt_path={trained_run}{ckpt}",
        f"paths.root_dir={trained_run.parents[3]}", f"paths.data_dir={tiny_data_dir.parent}",
    )  # fmt: skip
    _refused(proc, f"cannot change config group `{change}` when resuming")
    # No .hydra/resume-<stamp>/, no line added to train.log, no new run folder.
    assert _snapshot(tiny_data_dir, trained_run.parents[2]) == before
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- config groups
def _options(group: str) -> str:
    return " | ".join(sorted(p.stem for p in (CONF / group).glob("*.yaml")))


@pytest.mark.parametrize(
    ("module", "override", "group"),
    [
        ("ignav.train", "data=smok", "data"),
        ("ignav.train", "model=transfomer", "model"),
        ("ignav.train", "+experiment=smok", "experiment"),
        ("ignav.collect", "data=[smoke,smok]", "data"),
        ("ignav.features", "encoder=dino", "encoder"),
        ("ignav.evaluate", "logger=wandbb", "logger"),
        ("ignav.pretrain", "encoder=tinyy", "encoder"),
        ("ignav.stop_detector", "sim=fast", "sim"),
        ("ignav.dagger", "+experiment=dagger_smok", "experiment"),
    ],
)
def test_an_unknown_option_of_a_config_group_is_one_line_naming_the_options(
    tmp_path, module, override, group
):
    proc = _run(module, tmp_path, f"paths.root_dir={tmp_path}", override)
    line = _refused(proc, f"{override} is not valid (config group {group}): no {group}/")
    assert line.endswith(f"expected one of {_options(group)}"), line
    assert list(tmp_path.iterdir()) == []


def test_known_options_and_hydra_groups_are_left_to_hydra():
    from ignav.utils.run_dirs import unknown_option

    fine = ["data=smoke", "+experiment=[smoke]", "model=null", "hydra/launcher=joblib",
            "-m", "data=smoke,paper", "data.dir=/x", "~logger", "eval.sampling.k=2"]  # fmt: skip
    assert unknown_option(CONF, fine) is None
    assert unknown_option(CONF, ["-m", "data=smoke,nope"]).startswith("data=smoke,nope is not")
    assert unknown_option(CONF, ["--config-dir", "/mine", "data=mine"]) is None  # Hydra knows


# ---------------------------------------------------------------------------- collect, features
def test_collect_refuses_bad_sim_settings_before_any_work(tmp_path):
    proc = _run(
        "ignav.collect", tmp_path, f"paths.root_dir={tmp_path}", "data=smoke", "split=val",
        "sim.hfov_deg=0",
    )  # fmt: skip
    _refused(proc, "sim.hfov_deg=0 is not valid (horizontal field of view in degrees)")
    assert list(tmp_path.iterdir()) == []  # no .val.zarr.work/job.json, no run folder
    # The same refusal for a direct call (ignav.training.ensure_data).
    from ignav.data.collection import collect_split

    with pytest.raises(IgnavError, match=r"hfov_deg must be a number in \[1, 170\]"):
        collect_split(collect_cfg(tmp_path, "sim.hfov_deg=0"), "val")
    assert list(tmp_path.iterdir()) == []


def _truncated_copy(tiny_data_dir: Path, root: Path) -> Path:
    """The smoke val store under `root`/data/smoke with one rgb chunk cut in half."""
    data = root / "data" / "smoke"
    data.mkdir(parents=True)
    shutil.copytree(tiny_data_dir / "val.zarr", data / "val.zarr")
    chunk = next(p for p in sorted((data / "val.zarr/frames/rgb/c").rglob("*")) if p.is_file())
    chunk.write_bytes(chunk.read_bytes()[: chunk.stat().st_size // 2])
    return data


FEATURES = ("data=smoke", "split=val", "encoder=fused_cnn_gridhouse", "progress=false")


def test_features_on_a_truncated_chunk_keep_nothing_they_began(tiny_data_dir, tmp_path):
    data = _truncated_copy(tiny_data_dir, tmp_path)
    before = _snapshot(tmp_path)
    proc = _run("ignav.features", tmp_path, f"paths.root_dir={tmp_path}", *FEATURES)
    _refused(proc, f"{data / 'val.zarr'} is corrupted: reading frames/rgb failed")
    assert _snapshot(tmp_path) == before  # no partial feature group, no run folder


def test_features_on_a_truncated_chunk_say_where_a_resumed_group_is_kept(tiny_data_dir, tmp_path):
    from ignav.data.features_cache import FeatureWriter
    from ignav.models.encoder import build_encoder

    data = _truncated_copy(tiny_data_dir, tmp_path)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        enc = build_encoder(compose("features", overrides=list(FEATURES)).encoder)
    FeatureWriter(data / "val.zarr", enc.key, enc.dim, enc.fingerprint)  # an earlier run's start
    before = _snapshot(tmp_path)
    proc = _run("ignav.features", tmp_path, f"paths.root_dir={tmp_path}", *FEATURES)
    kept = data / "val.zarr" / "features" / enc.key
    line = _refused(proc, f"{data / 'val.zarr'} is corrupted")
    assert f"stay in {kept} so a rerun resumes them (delete that folder" in line, line
    assert _snapshot(tmp_path) == before


# ---------------------------------------------------------------------------- lookalike, report
QUICK = ["--spacing", "1.0", "--image-size", "32", "--side", "8", "--no-progress"]


def test_lookalike_refuses_an_out_holding_other_files(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    (tmp_path / "file").write_text("a file")
    before = _snapshot(tmp_path)
    proc = _run("ignav.analysis.lookalike", tmp_path, str(EPISODES), "--out", str(out), *QUICK)
    _refused(proc, f"--out {out} holds other files (notes.txt); pass a fresh folder")
    proc = _run(
        "ignav.analysis.lookalike", tmp_path, str(EPISODES), "--out", f"{tmp_path}/file", *QUICK
    )
    _refused(proc, f"--out {tmp_path}/file is a file")
    assert _snapshot(tmp_path) == before


def test_report_refuses_an_output_under_a_file(trained_run, tmp_path):
    (tmp_path / "file").write_text("a file")
    before = _snapshot(tmp_path, trained_run)
    out = tmp_path / "file" / "report.html"
    proc = _run("ignav.report", tmp_path, str(trained_run), "-o", str(out))
    _refused(proc, f"--output {out}: {tmp_path / 'file'} is a file, not a folder")
    assert _snapshot(tmp_path, trained_run) == before


# ---------------------------------------------------------------------------- evaluate: key names
@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ("eval.sampling.k=9", "eval.sampling.k must be an integer in 1..4, got 9"),
        (
            "eval.online.context_length=99",
            "eval.online.context_length=99 is larger than the model's 8 positions; use "
            "eval.online.context_length<=8",
        ),
        (
            "eval.goal_source=tracker",
            "ours: eval.goal_source=tracker fills a goal-pose input, but this checkpoint was "
            "trained with model.inputs=[]",
        ),
    ],
    ids=["k", "context_length", "goal_source"],
)
def test_evaluate_names_the_keys_as_they_are_spelled(
    tiny_data_dir, trained_run, tmp_path, bad, message
):
    before = _snapshot(tiny_data_dir, trained_run)
    proc = _run(
        "ignav.evaluate", tmp_path, f"paths.root_dir={tmp_path}", f"ckpt_path={trained_run}",
        f"episodes={tiny_data_dir / 'test.json.gz'}", "logger=none", "num_per_category=1", bad,
    )  # fmt: skip
    _refused(proc, message)
    assert list(tmp_path.iterdir()) == [] and _snapshot(tiny_data_dir, trained_run) == before


def test_a_run_refused_once_training_began_keeps_its_checkpoints(tmp_path, monkeypatch):
    def nan_after_a_checkpoint(cfg):
        (Path(cfg.paths.output_dir) / "checkpoints").mkdir(parents=True)
        (Path(cfg.paths.output_dir) / "checkpoints" / "last.ckpt").write_bytes(b"epoch 0")
        raise IgnavError("training loss became nan at epoch 1; the last checkpoint is kept")

    monkeypatch.setattr(ignav.train, "run", nan_after_a_checkpoint)
    proc = _run("ignav.train", tmp_path, f"paths.root_dir={tmp_path}", "+experiment=smoke")
    _refused(proc, "training loss became nan")
    (run,) = (tmp_path / "outputs" / "train" / "runs").iterdir()
    assert (run / "checkpoints" / "last.ckpt").read_bytes() == b"epoch 0"
