"""Run an ignav app, `python -m ignav.<app> args...`, inside the test process.

Starting a Python process that imports torch and Lightning costs about 5 s of CPU, and most app
tests need only the app's behaviour: its exit status, what it prints and what it writes. `run_app`
calls the app's `main()` with that argv, environment and working directory, captures what it
prints, maps `SystemExit` to a return code, and turns an uncaught exception into return code 1 with
its traceback in stderr, as the interpreter would. It restores what an app run changes in the
process: argv, environment, working directory, logging handlers, warning filters, Hydra's global
state and its HydraConfig, and torch's thread count. Every app is still started as a real process once
(`test_config_schema.py`'s end-to-end refusals, and one refusal each in `test_pretrain.py`,
`tests/dagger/` and `tests/report/`), so the process boundary itself (exit status, nothing printed
at import) stays checked.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import io
import logging
import os
import sys
import traceback
import warnings
from dataclasses import dataclass
from pathlib import Path

import torch
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig

# Step limits of 12 keep an app's rollouts to seconds where their results are not the point.
FAST_SIM = ("sim.step_limits.easy=12", "sim.step_limits.medium=12", "sim.step_limits.hard=12")

# The module whose `main` an app's `python -m` runs (a package runs its __main__).
_MAIN_MODULE = {"ignav.dagger": "ignav.dagger.__main__", "ignav.report": "ignav.report.__main__"}


@dataclass
class AppResult:
    """What `subprocess.run(..., capture_output=True, text=True)` would have returned."""

    returncode: int
    stdout: str
    stderr: str


def run_app(
    module: str, *args: str, cwd: str | Path | None = None, env: dict | None = None
) -> AppResult:
    """`python -m <module> <args>` in this process; `env` holds variables to set for the run."""
    main = importlib.import_module(_MAIN_MODULE.get(module, module)).main
    # Hydra finds conf/ relative to the app's file when the app runs as __main__ (as `python -m`
    # does), but as a package module when it is imported: make it look like the former.
    task = inspect.unwrap(main)
    task_module = task.__module__
    out, err = io.StringIO(), io.StringIO()
    saved_env, saved_cwd, saved_argv = dict(os.environ), os.getcwd(), sys.argv
    root = logging.getLogger()
    saved_handlers, saved_level = root.handlers[:], root.level
    threads = torch.get_num_threads()
    hydra_cfg = HydraConfig().cfg
    code = 0
    GlobalHydra.instance().clear()
    try:
        task.__module__ = "__main__"
        os.environ.update({k: str(v) for k, v in (env or {}).items()})
        if cwd is not None:
            os.chdir(cwd)
        sys.argv = [module.replace(".", "/") + ".py", *map(str, args)]
        with (
            warnings.catch_warnings(),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
        ):
            try:
                main()  # Hydra apps and argparse ones alike read sys.argv
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    print(exc.code, file=sys.stderr)
            except Exception:  # what the interpreter prints for an uncaught exception
                traceback.print_exc()
                code = 1
    finally:
        task.__module__ = task_module
        for handler in root.handlers:
            if handler not in saved_handlers:
                handler.close()
        root.handlers[:] = saved_handlers
        root.setLevel(saved_level)
        GlobalHydra.instance().clear()
        HydraConfig().cfg = hydra_cfg
        os.chdir(saved_cwd)
        sys.argv = saved_argv
        os.environ.clear()
        os.environ.update(saved_env)
        torch.set_num_threads(threads)
    return AppResult(code, out.getvalue(), err.getvalue())
