"""The one line `ignav.train` / `ignav.evaluate` print at the end: how to build the report of their run.

Inside a Hydra multirun the command names the sweep directory (every job of the sweep in one
report); otherwise the run directory.
"""

from __future__ import annotations

import shlex
from pathlib import Path


def _sweep_dir() -> Path | None:
    try:
        from hydra.core.hydra_config import HydraConfig

        hc = HydraConfig.get()
    except Exception:  # not inside a Hydra app
        return None
    if str(hc.mode) not in ("RunMode.MULTIRUN", "MULTIRUN"):
        return None
    return Path(str(hc.sweep.dir))


def report_command(run_dir) -> str:
    """`report: python -m ignav.report <dir>` for a run directory (its sweep's, in a multirun)."""
    target = _sweep_dir() or Path(str(run_dir))
    return f"report: python -m ignav.report {shlex.quote(str(target))}"
