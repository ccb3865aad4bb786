"""`python -m ignav <command>`: the front door runs each command's module as `python -m` would."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

from ignav.__main__ import COMMANDS

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=120
    )


def test_every_command_names_a_module_that_runs_on_its_own():
    for module, _ in COMMANDS.values():
        spec = importlib.util.find_spec(module)
        assert spec is not None, module
        if spec.submodule_search_locations:  # a package runs its __main__
            assert importlib.util.find_spec(f"{module}.__main__") is not None, module


def test_the_bare_front_door_lists_the_commands(tmp_path):
    proc = _run("ignav", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: python -m ignav <command>")
    for name, (module, _) in COMMANDS.items():
        assert f"  {name} " in proc.stdout and f"(python -m {module})" in proc.stdout
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_command_is_one_error_line(tmp_path):
    proc = _run("ignav", "trian", "+experiment=smoke", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"error: unknown command 'trian'; choose one of {', '.join(COMMANDS)}\n")
    assert list(tmp_path.iterdir()) == []


def test_a_command_refuses_as_its_module_does(tmp_path):
    args = (str(tmp_path / "missing.json.gz"), "--out", str(tmp_path / "out"))
    door = _run("ignav", "lookalike", *args, cwd=tmp_path)
    direct = _run("ignav.analysis.lookalike", *args, cwd=tmp_path)
    assert door.returncode == direct.returncode == 2
    assert door.stderr == direct.stderr and door.stderr.startswith("error: episode file ")
    assert len(door.stderr.splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_a_hydra_app_behind_the_front_door_keeps_its_name(tmp_path):
    proc = _run("ignav", "evaluate", "--cfg", "hydra", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "name: evaluate" in proc.stdout and list(tmp_path.iterdir()) == []
