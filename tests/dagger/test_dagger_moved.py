"""A DAgger run's fingerprint holds no cache location and its paths relative to the data root: a
finished run moved under another IGNAV_ROOT resumes there, and runs fingerprinted before keep theirs."""

from __future__ import annotations

import shutil
from pathlib import Path

import test_dagger
from app_runner import FAST_SIM, run_app
from test_dagger import _cfg

from ignav.dagger import loop
from ignav.dagger import rounds as R

ckpt = test_dagger.ckpt  # the round-0 policy fixture, built once for this module too


def _files(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and not p.is_symlink()
    }


def test_the_fingerprint_holds_no_cache_folder_and_paths_under_the_root_relative(
    tiny_data_dir,
    tmp_path,
    ckpt,
):
    def spec(root, *more):
        return R.run_spec(_cfg(tiny_data_dir, root, f"paths.root_dir={root}", *more), [], None)

    a = spec(tmp_path / "a")
    assert "distance_cache_dir" not in a["datamodule"]
    assert a == spec(tmp_path / "b") == spec(tmp_path / "a", "datamodule.distance_cache_dir=/c")
    probe = spec(tmp_path / "a", f"datamodule.in_view_probe={tmp_path / 'a/probes/p'}")
    assert probe["datamodule"]["in_view_probe"] == "<root>/probes/p"
    outside = spec(tmp_path / "a", "datamodule.in_view_probe=/elsewhere/p")
    assert outside["datamodule"]["in_view_probe"] == "/elsewhere/p"  # not under the root: as is
    # A run started before (its marker fingerprinted the legacy way) still resumes, unchanged.
    cfg = _cfg(tiny_data_dir, tmp_path / "a", f"dagger.round0_ckpt={ckpt}")
    legacy = loop._plan(cfg)
    legacy_spec = R.run_spec(cfg, R.base_fingerprints(legacy["store"]), str(legacy["ckpt"]), True)
    legacy_spec["rollout"] = legacy["spec"]["rollout"]
    R.write_marker(legacy["root"], legacy_spec)
    again = loop._plan(cfg)
    assert again["resume"] and again["fingerprint"] == R.fingerprint_of(legacy_spec)
    assert again["fingerprint"] != legacy["fingerprint"]


def test_a_finished_run_moved_under_another_root_resumes_there(
    tiny_data_dir,
    tmp_path,
    ckpt,
    monkeypatch,
    one_torch_thread,
):
    def args(root: Path) -> list[str]:
        return [
            "+experiment=dagger_smoke", "logger=none", f"paths.root_dir={root}",
            f"data.dir={tiny_data_dir}", f"dagger.dir={root / 'dagger'}",
            f"dagger.round0_ckpt={ckpt}", "dagger.num_shards=1", "dagger.eval_num_per_category=1",
            *FAST_SIM, f"hydra.run.dir={root / 'hydra'}",
        ]  # fmt: skip

    first = run_app("ignav.dagger", *args(tmp_path / "a"), cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    shutil.move(tmp_path / "a", tmp_path / "b")  # the old root is gone
    root = tmp_path / "b" / "dagger"
    before = _files(root)
    calls = []
    monkeypatch.setattr(loop, "rollout_shard", lambda task: calls.append(task) or {})
    monkeypatch.setattr(loop, "_train", lambda *a: calls.append(a) or "")
    moved = run_app("ignav.dagger", *args(tmp_path / "b"), cwd=tmp_path)
    assert moved.returncode == 0, moved.stderr[-3000:]
    assert f"ignav.dagger: resuming {root}" in moved.stdout
    assert calls == []  # nothing rolled out or trained again
    after = _files(root)
    assert {k: v for k, v in after.items() if k in before} == before  # finished rounds untouched
