"""The research wing stays a wing: no module of the core imports `ignav.analysis`, and importing
the package loads nothing (`measure` and `demo` run without torch: tests/sim/test_scenes.py)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "ignav"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names |= {node.module, *(f"{node.module}.{a.name}" for a in node.names)}
    return names


def test_no_core_module_imports_the_analysis_wing():
    offenders = [
        str(path.relative_to(PACKAGE))
        for path in sorted(PACKAGE.rglob("*.py"))
        if "analysis" not in path.relative_to(PACKAGE).parts[:1]
        and any(n == "ignav.analysis" or n.startswith("ignav.analysis.") for n in _imports(path))
    ]
    assert offenders == []


def test_the_package_imports_no_tool():
    code = "import sys, ignav.analysis; print(sorted(m for m in sys.modules if m.startswith('ignav.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['ignav.analysis']"
