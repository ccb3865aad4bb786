"""A built wheel runs without the source tree: it ships the Hydra configs as package data
(`ignav/conf`), and an app composes them from the installed package, from any working directory."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import venv
from importlib.metadata import version
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _build_wheel(tmp: Path) -> Path:
    """`pip wheel` of a copy of the sources (the checkout gets no build/ or egg-info)."""
    src = tmp / "src"
    for name in ("pyproject.toml", "README.md"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(REPO / "conf", src / "conf", ignore=ignore)
    shutil.copytree(REPO / "ignav", src / "ignav", symlinks=True, ignore=ignore)
    # The build backend is this environment's setuptools when it is new enough (no index needed).
    isolation = [] if int(version("setuptools").split(".")[0]) < 68 else ["--no-build-isolation"]
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *isolation, str(src), "-w",
         str(tmp / "dist")],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    (wheel,) = (tmp / "dist").glob("ignav-*.whl")
    return wheel


def test_checkout_links_its_one_conf_tree():
    link = REPO / "ignav" / "conf"
    assert link.is_symlink() and link.resolve() == (REPO / "conf").resolve()


def test_every_app_reads_the_packaged_conf():
    # `../conf` from ignav/ would be the checkout's conf/, which a wheel does not have.
    apps = 0
    for module in (REPO / "ignav").rglob("*.py"):
        for path in re.findall(r'hydra_app\("([^"]+)"', module.read_text()):
            where = os.path.normpath(module.parent / path)
            assert where == str(REPO / "ignav" / "conf"), f"{module.relative_to(REPO)}: {path!r}"
            apps += 1
    assert apps >= 8


@pytest.mark.slow  # ~13-27 s: builds the wheel, then collects, trains and tests the smoke run
def test_wheel_runs_smoke_from_an_empty_folder(tmp_path):
    wheel = _build_wheel(tmp_path)
    # A fresh venv holding only the wheel; its dependencies come from this environment's
    # site-packages as a plain path entry (so this environment's editable ignav is not seen).
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    fresh_site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    Path(fresh_site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
         str(wheel)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    where = subprocess.run(
        [python, "-c", "import ignav; print(ignav.CONF_DIR)"],
        check=True, capture_output=True, text=True, cwd=tmp_path,
    ).stdout.strip()  # fmt: skip
    assert Path(where) == Path(fresh_site) / "ignav" / "conf"
    assert not Path(where).is_symlink() and (Path(where) / "train.yaml").is_file()

    empty = tmp_path / "empty"
    empty.mkdir()
    root = tmp_path / "root"
    env = {**os.environ, "IGNAV_ROOT": str(root), "WANDB_MODE": "offline"}
    env.pop("PYTHONPATH", None)
    proc = subprocess.run(
        [python, "-m", "ignav.train", "+experiment=smoke"],
        capture_output=True, text=True, cwd=empty, env=env, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ignav.train finished" in proc.stdout
    assert "test accuracy" in proc.stdout
    assert list(empty.iterdir()) == []  # everything went under IGNAV_ROOT
    (run,) = (root / "outputs" / "train" / "runs").iterdir()
    assert (run / "config.yaml").is_file() and list((run / "checkpoints").glob("*.ckpt"))
