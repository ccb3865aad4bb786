"""Start-up cost of the apps: `--help` and `--cfg job` compose the config without importing torch or
Lightning (those take seconds; only a job that runs needs them)."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

# Runs the app as `python -m` does, then reports which heavy modules the run imported.
_PROBE = """
import runpy, sys
sys.argv = [{module!r}, *{args!r}]
try:
    runpy.run_module({module!r}, run_name="__main__", alter_sys=True)
except SystemExit as exit:
    assert exit.code in (None, 0), exit.code
print("HEAVY", sorted(m for m in ("torch", "lightning", "numba", "zarr") if m in sys.modules))
"""


CASES = [
    (module, args)
    for module, override in (
        ("ignav.train", "+experiment=smoke"),
        ("ignav.evaluate", "eval.sampling.k=1"),
    )
    for args in (("--help",), ("--cfg", "job"), (override, "--cfg", "job"))
]


@pytest.mark.parametrize(("module", "args"), CASES)
def test_help_and_cfg_import_no_torch(module, args, tmp_path):
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE.format(module=module, args=list(args))],
        capture_output=True, text=True, cwd=tmp_path, timeout=60,
    )  # fmt: skip
    seconds = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY []" in proc.stdout, proc.stdout[-300:]
    assert "task_name" in proc.stdout or "== Config ==" in proc.stdout
    # Composing alone takes well under a second on an idle core; the bound leaves room for a
    # machine busy with other tests (torch + Lightning alone took ~4 s here).
    assert seconds < 10, seconds
    assert list(tmp_path.iterdir()) == []  # --help / --cfg write no run folder
