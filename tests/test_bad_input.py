"""Bad input never damages data: refused commands exit 2 with one `error:` line and touch nothing.

The apps run in this process (tests/app_runner.py); test_config_schema.py starts each as a real one.

The typed config checks have their own file (test_config_schema.py).
"""

from __future__ import annotations

import dataclasses
import gzip
import os
from pathlib import Path

import pytest
from app_runner import AppResult, run_app
from collect_fixtures import TINY_SCENES, collect_cfg
from hydra import compose, initialize_config_dir

import ignav.train  # noqa: F401  (registers the run-dir resolver)
from ignav.errors import IgnavError
from ignav.sim.episodes import load_episodes, save_episodes

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "conf")
EPISODES = ROOT / "tests" / "sim" / "data" / "episodes_format0.json.gz"  # 3 episodes, gridhouse/1


def _run(module: str, cwd: Path, *args: str) -> AppResult:
    return run_app(module, *args, cwd=cwd, env={"WANDB_MODE": "offline"})


def _one_error_line(proc: AppResult, message: str) -> None:
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), proc.stderr[-3000:]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# ---------------------------------------------------------------------------- done
@pytest.mark.slow
def test_evaluate_refuses_episodes_of_a_scene_that_is_not_theirs(tmp_path):
    # The episodes were sampled in gridhouse/1; this file says gridhouse/987654.
    moved = [dataclasses.replace(e, scene_id="gridhouse/987654") for e in load_episodes(EPISODES)]
    save_episodes(tmp_path / "other.json.gz", moved)
    proc = _run(
        "ignav.evaluate",
        tmp_path,
        f"paths.root_dir={tmp_path}",
        "agent=expert",
        f"episodes={tmp_path / 'other.json.gz'}",
        "logger=csv",
    )
    _one_error_line(proc, "episode '1-00000' does not fit its scene gridhouse/987654: ")
    runs = list((tmp_path / "outputs").rglob("*"))
    written = [p for p in runs if p.is_file() and ".hydra" not in p.parts and p.suffix != ".log"]
    assert written == []  # no tables, per-episode lines or videos


@pytest.mark.slow
def test_collect_of_an_empty_split_leaves_the_existing_store(tmp_path):
    data = tmp_path / "data" / "smoke"
    (data / "val.zarr").mkdir(parents=True)
    (data / "val.zarr" / "zarr.json").write_text('{"a good store": true}')
    (data / "val.json.gz").write_bytes(gzip.compress(b'{"episodes": []}', mtime=0))
    before = _snapshot(data)
    for bad in ("data.scenes.val.count=0", "data.episodes_per_category.val=0"):
        proc = _run(
            "ignav.collect", tmp_path, f"paths.root_dir={tmp_path}", "data=smoke", "split=val", bad
        )
        _one_error_line(proc, f"{bad} is not valid")
        assert _snapshot(data) == before and sorted(p.name for p in data.iterdir()) == [
            "val.json.gz",
            "val.zarr",
        ]


# ---------------------------------------------------------------------------- still to fix
@pytest.mark.slow
def test_collect_refuses_an_out_that_is_the_dataset_folder(tmp_path):
    data = tmp_path / "data" / "smoke"
    data.mkdir(parents=True)
    (data / "val.json.gz").write_bytes(b"another split's episodes")
    (data / "notes.txt").write_text("the user's")
    before = _snapshot(data)
    proc = _run(
        "ignav.collect",
        tmp_path,
        f"paths.root_dir={tmp_path}",
        "data=smoke",
        "data.image_size=32",
        "split=train",
        f"out={data}",
        "workers=1",
        "progress=false",
        *TINY_SCENES,
    )
    assert _snapshot(data) == before, "collect replaced the dataset folder"
    _one_error_line(proc, "")


def test_collect_split_refuses_an_empty_dataset(tmp_path):
    from ignav.data.collection import collect_split

    with pytest.raises(IgnavError, match="count"):
        collect_split(collect_cfg(tmp_path, "data.scenes.val.count=0"), "val")
    assert not (tmp_path / "data" / "smoke" / "val.zarr").exists()


@pytest.mark.slow
def test_collect_rebuilds_a_lost_episode_file_from_its_store(tmp_path):
    from ignav.data.collection import collect_split

    cfg = collect_cfg(tmp_path, "data.scenes.val.count=1")
    store = collect_split(cfg, "val")
    episodes = store.with_suffix(".json.gz")
    first = episodes.read_bytes()
    stamp = (store / "zarr.json").stat().st_mtime_ns
    episodes.unlink()
    collect_split(cfg, "val")
    assert episodes.read_bytes() == first  # rebuilt from the store, byte for byte
    assert (store / "zarr.json").stat().st_mtime_ns == stamp  # the store was not recollected


def _train_cfg(*overrides: str):
    with initialize_config_dir(CONF, version_base="1.3"):
        return compose("train", overrides=["+experiment=smoke", *overrides])


def test_train_resumes_from_a_run_directory_like_evaluate(tmp_path):
    import torch
    from omegaconf import OmegaConf

    from ignav.eval.checkpoints import resolve_checkpoint
    from ignav.training import resume_config

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    OmegaConf.save(_train_cfg(), run / "config.yaml")
    torch.save({"callbacks": {}}, run / "checkpoints" / "last.ckpt")
    cfg = _train_cfg(f"ckpt_path={run}")
    resumed = resume_config(cfg, [f"ckpt_path={run}"])
    assert Path(resumed.ckpt_path) == resolve_checkpoint(run).resolve()


@pytest.mark.slow
def test_train_with_a_file_that_is_not_a_checkpoint(tiny_data_dir, tmp_path):
    bogus = tmp_path / "random.ckpt"
    bogus.write_bytes(os.urandom(4096))
    proc = _run(
        "ignav.train",
        tmp_path,
        "+experiment=smoke",
        f"paths.root_dir={tmp_path}",
        f"paths.data_dir={tiny_data_dir.parent}",
        f"ckpt_path={bogus}",
    )
    _one_error_line(proc, "")
    assert "random.ckpt" in proc.stderr


def test_an_experiment_with_another_model_builds_or_names_the_conflict():
    from ignav.utils.instantiate import instantiate

    cfg = _train_cfg("model=gru")
    try:
        module = instantiate(cfg.model)
    except IgnavError as err:  # acceptable: a message that names the conflicting override
        assert "model=gru" in str(err) and "experiment" in str(err), str(err)
    else:
        assert type(module.policy).__name__ == "BCGRU"


def test_a_dataset_folder_given_as_a_store_is_named_as_such(tiny_data_dir):
    from ignav.data.store import TrajectoryStore

    with pytest.raises(IgnavError) as info:
        TrajectoryStore.open(tiny_data_dir)
    text = str(info.value)
    assert "missing []" not in text and "train.zarr" in text, text


def test_zero_episodes_per_category_is_refused_by_the_sampler():
    from ignav.eval.episodes import sample_per_category

    with pytest.raises(IgnavError, match="num_per_category"):
        sample_per_category(load_episodes(EPISODES), 0)


def test_a_refused_command_leaves_no_run_directory_and_a_used_one_untouched(tmp_path):
    proc = _run("ignav.train", tmp_path, "trainer.max_epochs=-5", f"hydra.run.dir={tmp_path}/run")
    _one_error_line(proc, "trainer.max_epochs=-5 is not valid")
    assert not (tmp_path / "run").exists()
    # A run directory that existed is left as it was, byte for byte: what Hydra added goes.
    kept = tmp_path / "kept"
    (kept / "checkpoints").mkdir(parents=True)
    (kept / "checkpoints" / "last.ckpt").write_bytes(b"weights")
    before = _snapshot(kept)
    proc = _run("ignav.evaluate", tmp_path, f"hydra.run.dir={kept}")  # no test episodes there
    assert proc.returncode == 2 and proc.stderr.startswith("error: episode file")
    assert _snapshot(kept) == before and sorted(p.name for p in kept.iterdir()) == ["checkpoints"]
