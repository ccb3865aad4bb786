"""The Dockerfile (no image is built here: no container engine in the test environment). Its install
step runs as a shell script against a fake `pip`: CPU torch from the CPU wheel index at
pyproject's pin by default, PyPI's (CUDA) torch with `--build-arg TORCH=cuda`, anything else
refused; every COPY source exists."""

from __future__ import annotations

import os
import re
import shutil
import stat
import subprocess
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CPU_INDEX = r"https://\S+/whl/cpu"  # PyTorch's CPU wheel index


def _instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs, continuation lines joined, comments dropped."""
    text = (REPO / "Dockerfile").read_text()
    lines = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    joined = re.sub(r"\\\n", " ", "\n".join(lines))
    return [
        (m.group(1).upper(), m.group(2).strip())
        for m in re.finditer(r"^(\w+)\s+(.*)$", joined, flags=re.M)
    ]


def _torch_pin() -> str:
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (pin,) = (d for d in deps if re.match(r"torch\b", d))
    return pin


def _install(tmp_path: Path, torch: str | None) -> tuple[subprocess.CompletedProcess, list[str]]:
    """Run the Dockerfile's RUN step as Docker would (`/bin/sh -c`, build args in the environment),
    with a `pip` that only records its arguments."""
    (run,) = (args for name, args in _instructions() if name == "RUN")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    pip = bin_dir / "pip"
    pip.write_text(f'#!/bin/sh\necho "$*" >> {tmp_path}/pip.log\n')
    pip.chmod(pip.stat().st_mode | stat.S_IEXEC)
    work = tmp_path / "ignav"
    work.mkdir()
    shutil.copy(REPO / "pyproject.toml", work)
    defaults = dict(
        args.split("=", 1) for name, args in _instructions() if name == "ARG" and "=" in args
    )
    env = {**os.environ, **defaults, "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    if torch is not None:
        env["TORCH"] = torch
    proc = subprocess.run(["/bin/sh", "-c", run], cwd=work, env=env, capture_output=True, text=True)
    log = tmp_path / "pip.log"
    return proc, log.read_text().splitlines() if log.exists() else []


def test_the_default_image_installs_cpu_torch_at_the_pinned_version(tmp_path):
    proc, calls = _install(tmp_path, None)
    assert proc.returncode == 0, proc.stderr
    assert len(calls) == 2 and calls[1] == "install -e .[dev]"
    assert re.fullmatch(rf"install {re.escape(_torch_pin())} --index-url {CPU_INDEX}", calls[0])


def test_the_cuda_build_arg_keeps_pypi_torch(tmp_path):
    proc, calls = _install(tmp_path, "cuda")
    assert proc.returncode == 0, proc.stderr
    assert calls == ["install -e .[dev]"]


@pytest.mark.parametrize("value", ["rocm", "gpu", ""])
def test_another_torch_build_arg_is_refused(value, tmp_path):
    proc, calls = _install(tmp_path, value)
    assert proc.returncode == 2 and calls == []
    assert proc.stderr.strip() == (
        f"error: --build-arg TORCH={value}: choose cpu (the default) or cuda"
    )


def test_copy_sources_exist_and_the_readme_names_both_builds():
    instructions = _instructions()
    assert ("ARG", "TORCH=cpu") in instructions
    for name, args in instructions:
        if name == "COPY":
            *sources, _dest = args.split()
            for source in sources:
                assert (REPO / source).exists(), source
    readme = (REPO / "README.md").read_text()
    assert "docker build -t ignav ." in readme
    assert "docker build --build-arg TORCH=cuda" in readme
