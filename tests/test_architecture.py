"""docs/ARCHITECTURE.md's import rules, checked against the code by an AST scan (no module imported).

The rooms table ("Rooms and what each may import") is read from the doc: each row names its room
(packages `sim/`, modules `ignav/task.py`, the entry points) and, in its last column, what it may
import: backticked names are rooms or modules of `ignav` (`sim`, `sim.step_inputs`), optionally
followed by "(`a`, `b` only)", the only modules of the row that may use them; an unbackticked name
with such a restriction is a package (lightning); "everything" is every row above. A row imports only
rows above it; every room may import `ignav`, `task`, `errors` and `io`. Besides the table: no module
imports an entry point, `ignav/sim/` never imports torch or lightning, `models/policy.py` never
lightning.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ignav"
DOC = ROOT / "docs" / "ARCHITECTURE.md"
BASE = ("ignav", "ignav.task", "ignav.errors", "ignav.io")  # every room may import these
NEVER = {"ignav.sim": ("torch", "lightning"), "ignav.models.policy": ("lightning",)}


@dataclass
class Row:
    """One row of the rooms table: the modules it covers and what they may import."""

    index: int
    patterns: list[str]  # module names; a package name covers its submodules
    everything: bool = False
    rooms: list[tuple[str, tuple[str, ...] | None]] = field(default_factory=list)  # (target, only)
    packages: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)  # (name, only)
    entry_points: bool = False


def _expand(token: str) -> list[str]:
    """`ignav/{a,b}.py` -> [ignav/a.py, ignav/b.py]."""
    m = re.search(r"\{([^}]*)\}", token)
    if not m:
        return [token]
    return [x for part in m.group(1).split(",") for x in _expand(token.replace(m.group(0), part))]


def _module_of(token: str) -> str:
    """A room token of the first column -> a module name (`sim/` -> ignav.sim)."""
    path = token.removeprefix("ignav/").rstrip("/").removesuffix(".py").removesuffix("/__init__")
    return "ignav" if path in ("", "__init__") else "ignav." + path.replace("/", ".")


def _split_items(cell: str) -> list[str]:
    """Comma-separated items of a cell, commas inside parentheses kept."""
    items, depth, cur = [], 0, ""
    for ch in cell:
        depth += ch == "("
        depth -= ch == ")"
        if ch == "," and depth == 0:
            items.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [i for i in [*items, cur.strip()] if i]


def _only(item: str) -> tuple[str, ...] | None:
    """The modules of "(`a`, `b` only)" after an item's name; None: no restriction."""
    m = re.search(r"\(([^)]*)\)", item)
    if not m or not re.search(r"\bonly\b", m.group(1)):
        return None
    return tuple(re.findall(r"`([^`]+)`", m.group(1)))


def parse_rooms(text: str) -> list[Row]:
    """The rooms table of ARCHITECTURE.md, in order."""
    lines = text.splitlines()
    start = lines.index("| room | owns | may import |") + 2
    rows = []
    for line in lines[start:]:
        if not line.startswith("| "):
            break
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        room, may = cells[0], cells[-1]
        patterns = [_module_of(t) for tok in re.findall(r"`([^`]+)`", room) for t in _expand(tok)]
        row = Row(len(rows), patterns, entry_points=room.startswith("entry points"))
        for item in _split_items(may):
            if item.startswith("everything"):
                row.everything = True
            elif item.startswith("`"):
                target = "ignav." + item[1:].split("`")[0]
                row.rooms.append((target, _only(item)))
            elif (only := _only(item)) is not None:
                row.packages.append((item.split()[0], only))
        rows.append(row)
    return rows


def _covers(pattern: str, module: str) -> bool:
    return module == pattern or (pattern != "ignav" and module.startswith(pattern + "."))


def row_of(rows: list[Row], module: str) -> Row | None:
    """The most specific row covering `module` (an entry point's own row beats its package's)."""
    best = None
    for row in rows:
        for pattern in row.patterns:
            if _covers(pattern, module) and (best is None or len(pattern) > len(best[1])):
                best = (row, pattern)
    return best[0] if best else None


def module_names(root: Path = PACKAGE) -> dict[str, Path]:
    """Every module under ignav/ (a package's `__init__` under the package's name)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports_of(source: str, known: set[str]) -> list[tuple[str, int]]:
    """(module, line) of every import in `source`, deferred ones included: for `from a import b`,
    a.b when that is a module, else a."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.append((sub if sub in known else node.module, node.lineno))
    return out


def entry_point_modules(rows: list[Row], sources: dict[str, str]) -> set[str]:
    """The entry points row's modules, every `__main__`, and every module with a `@hydra_app`."""
    out = {m for m in sources if m.endswith(".__main__") or "@hydra_app(" in sources[m]}
    for row in rows:
        if row.entry_points:
            out |= {m for m in sources if any(_covers(p, m) for p in row.patterns)}
    return out


def violations(rows: list[Row], sources: dict[str, str]) -> list[str]:
    """Every import of `sources` ({module: source}) that breaks the rules, as readable lines."""
    known = set(sources)
    apps = entry_point_modules(rows, sources)
    bad = []
    for module, source in sorted(sources.items()):
        row = row_of(rows, module)
        if row is None:
            bad.append(f"{module}: no row of the rooms table covers it")
            continue
        stem = module.rsplit(".", 1)[-1]
        for target, line in imports_of(source, known):
            where = f"{module}:{line} imports {target}"
            top = target.split(".")[0]
            if top != "ignav":
                if any(_covers(m, module) and top in names for m, names in NEVER.items()):
                    bad.append(f"{where}: never allowed there")
                for name, only in row.packages:
                    if top == name and stem not in only:
                        bad.append(f"{where}: only {', '.join(only)} of its row may")
                continue
            if target in apps and target != module:
                bad.append(f"{where}: an entry point (its library belongs in a room)")
                continue
            if target in BASE or row_of(rows, target) is row:
                continue
            if row.everything:
                owner = row_of(rows, target)
                if owner is None or owner.index >= row.index:
                    bad.append(f"{where}: 'everything' is every row above, not below")
                continue
            if not any(
                _covers(t, target) and (only is None or stem in only) for t, only in row.rooms
            ):
                bad.append(f"{where}: not in its row's 'may import'")
    return bad


@pytest.fixture(scope="module")
def rows() -> list[Row]:
    return parse_rooms(DOC.read_text())


@pytest.fixture(scope="module")
def sources() -> dict[str, str]:
    return {name: path.read_text() for name, path in module_names().items()}


def test_every_module_keeps_the_rooms_tables_import_rules(rows, sources):
    assert violations(rows, sources) == []


def test_every_row_names_real_modules_and_imports_only_rows_above_it(rows, sources):
    for row in rows:
        for pattern in row.patterns:
            assert any(_covers(pattern, m) for m in sources), f"{pattern}: no such module"
        for target, only in row.rooms:
            owner = row_of(rows, target)
            assert owner is not None and owner.index < row.index, f"row {row.patterns}: {target}"
            assert any(_covers(target, m) for m in sources), f"{target}: no such module"
            for stem in only or ():
                assert any(m.rsplit(".", 1)[-1] == stem for m in sources), stem


def test_the_apps_are_the_entry_points_row(rows, sources):
    """Every Hydra app and `__main__` is in the entry points row (so its rules are the apps')."""
    (row,) = [r for r in rows if r.entry_points]
    listed = {m for m in sources if any(_covers(p, m) for p in row.patterns)}
    assert entry_point_modules(rows, sources) == listed
    assert {"ignav.train", "ignav.features", "ignav.evaluate", "ignav.dagger.__main__"} <= listed


def test_the_scan_finds_each_kind_of_broken_rule(rows, sources):
    """The checker itself: each rule, broken once in a copy of the code, is reported."""
    broken = dict(sources)
    broken["ignav.sim.render"] += "\nimport torch\n"
    broken["ignav.models.policy"] += "\nimport lightning as L\n"
    broken["ignav.data.windows"] += "\nfrom ignav.models import in_view\n"
    broken["ignav.data.store"] += "\nimport lightning\n"
    broken["ignav.eval.tables"] += "\nfrom ignav.report.hint import report_command\n"
    broken["ignav.dagger.loop"] += "\nfrom ignav.train import run\n"
    broken["ignav.bench.sim"] += "\nimport ignav.features\n"
    broken["ignav.newroom"] = "x = 1\n"
    found = violations(rows, broken)
    cases = (
        ("ignav.sim.render", "never allowed"),
        ("ignav.models.policy", "never allowed"),
        ("ignav.data.windows", "not in its row"),
        ("ignav.data.store", "only datamodule of its row"),
        ("ignav.eval.tables", "not in its row"),
        ("ignav.dagger.loop", "an entry point"),
        ("ignav.bench.sim", "an entry point"),
        ("ignav.newroom", "no row"),
    )
    for module, why in cases:
        assert any(line.startswith(module) and why in line for line in found), (module, found)
    assert {line.split(":")[0] for line in found} == {module for module, _ in cases}
