"""Every study script of experiments/ imports (as a module: its main does not run) and reaches ignav
through public names only: no `from ignav... import _x`, no `ignav...._x` attribute."""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SCRIPTS = sorted(EXPERIMENTS.rglob("*.py"))


def private_uses(source: str) -> list[str]:
    """`name (line N)` for each private ignav name the source imports or reads as an attribute."""
    tree = ast.parse(source)
    found, ignav_names = [], set()  # names bound to ignav modules or objects
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "ignav":
                    ignav_names.add(a.asname or "ignav")
                    found += [
                        f"{a.name} (line {node.lineno})" for p in a.name.split(".") if _private(p)
                    ]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "ignav":
            parts = node.module.split(".")
            found += [f"{node.module} (line {node.lineno})" for p in parts if _private(p)]
            for a in node.names:
                ignav_names.add(a.asname or a.name)
                if _private(a.name):
                    found.append(f"{node.module}.{a.name} (line {node.lineno})")
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            root = node.value
            while isinstance(root, ast.Attribute):
                root = root.value
            if isinstance(root, ast.Name) and root.id in ignav_names:
                found.append(f"{ast.unparse(node)} (line {node.lineno})")
    return found


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_there_are_scripts_to_check():
    assert len(SCRIPTS) >= 30


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: str(p.relative_to(EXPERIMENTS)))
def test_a_script_uses_only_public_ignav_names(script):
    assert private_uses(script.read_text()) == []


def test_the_private_name_check_finds_each_form():
    source = (
        "import ignav.models.pretrainer as P\nfrom ignav.models import pretrainer\n"
        "from ignav.bench import features as bench\nfrom ignav.models.pretrainer import _pair\n"
        "from ignav._hidden import x\nimport ignav.eval\n"
        "P._build(1); pretrainer._step; bench.x._y; ignav.eval._z; other._fine; P.__name__\n"
    )
    assert sorted(u.split(" (")[0] for u in private_uses(source)) == sorted(
        [
            "ignav.models.pretrainer._pair",
            "ignav._hidden",
            "P._build",
            "pretrainer._step",
            "bench.x._y",
            "ignav.eval._z",
        ]
    )


def test_every_script_imports_without_running(monkeypatch, tmp_path):
    monkeypatch.setattr(sys, "argv", ["script"])  # a script that ran would fail on its arguments
    monkeypatch.setenv("IGNAV_ROOT", str(tmp_path))  # some scripts name their outputs from it
    for script in SCRIPTS:
        monkeypatch.syspath_prepend(str(script.parent))  # scripts import their siblings by name
        name = "experiments_" + "_".join(script.relative_to(EXPERIMENTS).with_suffix("").parts)
        spec = importlib.util.spec_from_file_location(name, script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        for sibling in {p.stem for p in script.parent.glob("*.py")}:  # siblings of one folder only
            sys.modules.pop(sibling, None)
