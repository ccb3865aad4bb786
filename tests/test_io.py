"""Atomic writes: a killed build leaves only a recognisable temp copy, and the next build removes it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ignav.io import atomic_dir, remove_stale_temp_dirs

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "offline"}


def _killed_build(final: Path) -> Path:
    """Run atomic_dir(final) in a process that SIGKILLs itself mid-build; returns its temp copy."""
    code = textwrap.dedent(
        """
        import os, signal, sys
        from ignav.io import atomic_dir
        with atomic_dir(sys.argv[1]) as tmp:
            (tmp / "part.bin").write_bytes(b"x" * 1000)
            print(tmp, flush=True)
            os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(final)], env=ENV, capture_output=True, text=True
    )
    assert proc.returncode == -9, proc.stderr
    tmp = Path(proc.stdout.strip())
    assert tmp.parent == final.parent and (tmp / "part.bin").exists()
    return tmp


def test_rerun_removes_the_temp_copy_a_kill_left(tmp_path):
    final = tmp_path / "train.zarr"
    leaked = [_killed_build(final), _killed_build(final)]
    assert not final.exists()
    with atomic_dir(final) as tmp:
        (tmp / "done").write_text("ok")
    assert (final / "done").read_text() == "ok"
    assert not any(p.exists() for p in leaked)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["train.zarr"]


def test_only_this_paths_unlocked_copies_are_removed(tmp_path):
    final = tmp_path / "val.zarr"
    stale = _killed_build(final)
    others = [
        _killed_build(tmp_path / "val.zarr2"),  # another final path's copy
        tmp_path / ".val.zarr.tmp-notmine0",  # not the temp pattern
        tmp_path / ".val.zarr.work",  # collect's resumable work folder
        tmp_path / "val.zarr.tmp-0123abcd",  # not dot-prefixed: a user's folder
    ]
    for p in others[1:]:
        p.mkdir()
    (tmp_path / ".val.zarr.tmp-89abcdef").write_text("a file, not a build's directory")
    others.append(tmp_path / ".val.zarr.tmp-89abcdef")
    # A build of the same path that is still running keeps its copy.
    code = textwrap.dedent(
        """
        import sys, time
        from ignav.io import atomic_dir
        with atomic_dir(sys.argv[1]) as tmp:
            print(tmp, flush=True)
            sys.stdin.readline()
        """
    )
    live = subprocess.Popen(
        [sys.executable, "-c", code, str(final)],
        env=ENV,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        running = Path(live.stdout.readline().strip())
        assert running.is_dir()
        assert not stale.exists()  # the live build's own sweep removed the killed one's copy
        stale = _killed_build(final)
        assert remove_stale_temp_dirs(final) == [stale]
        assert running.is_dir() and all(p.exists() for p in others)
    finally:
        live.communicate("\n", timeout=60)
    assert live.returncode == 0 and final.is_dir() and not running.exists()


@pytest.mark.slow
def test_collect_killed_during_final_assembly_cleans_up_on_rerun(tmp_path):
    """SIGKILL collect just before its store is renamed into place; the rerun leaves no temp copy."""
    args = [
        f"paths.root_dir={tmp_path}",
        "data=smoke",
        "data.image_size=32",
        "split=val",
        "workers=1",
        "progress=false",
        "+sim.scene.min_size=6",
        "+sim.scene.max_size=7",
        "+sim.scene.max_rooms=3",
    ]
    # Kill at the rename of the store's temp copy: the whole store has been written beside it.
    code = textwrap.dedent(
        """
        import os, runpy, signal, sys
        from pathlib import Path
        real = os.replace
        def replace(src, dst, *a, **k):
            if Path(src).name.startswith(".val.zarr.tmp-") and Path(src).is_dir():
                os.kill(os.getpid(), signal.SIGKILL)
            return real(src, dst, *a, **k)
        os.replace = replace
        sys.argv = ["ignav.collect", *sys.argv[1:]]
        runpy.run_module("ignav.collect", run_name="__main__")
        """
    )
    data = tmp_path / "data" / "smoke"
    killed = subprocess.run(
        [sys.executable, "-c", code, *args], env=ENV, capture_output=True, text=True, cwd=tmp_path
    )
    assert killed.returncode == -9, killed.stderr[-2000:]
    leaked = list(data.glob(".val.zarr.tmp-*"))
    assert len(leaked) == 1 and (leaked[0] / "zarr.json").exists()
    assert not (data / "val.zarr").exists()
    rerun = subprocess.run(
        [sys.executable, "-m", "ignav.collect", *args],
        env=ENV,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert (data / "val.zarr" / "zarr.json").exists() and (data / "val.json.gz").exists()
    assert not list(data.glob(".*")), list(data.glob(".*"))  # no temp copy, no work folder
