"""`python -m ignav.bench all [--json] [--out FILE] [--tiny] [--stages a,b]`: the GPU figures in one run.

Runs the stages of STAGES one after another in this process, each under its own time budget, and
writes everything to one JSON file (`--out`, else `$OUT/ignav_bench_all.json` where OUT is set; it
is rewritten after every stage, so a run killed part-way keeps the stages it finished):

- `features`: feature-cache job and bare-encoder images/s (`ignav.bench.features`);
- `train`: cached-feature training steps/s at batch 16, on-the-fly and end-to-end figures
  (`ignav.bench.train`);
- `rollout`: batched rollout steps/s at 1, 8 and 32 envs (`ignav.bench.rollout`);
- `localize`: `ignav.bench.localize`, where that module exists (else skipped, with the reason).

The full run uses DINOv2 ViT-B/14 with registers and seeded random weights (built from the HF
config in conf/encoder/, no download; the speed is that of pretrained weights), `encoder.dtype=auto`
(bf16 on CUDA) and the paper-size decoder, on CUDA when present. `--tiny` swaps in the tiny encoder
and decoder and a few steps: a smoke test of the whole run in seconds on a CPU, figures meaningless.

A stage's budget is soft: it stops measuring once it is spent and reports what it measured
(`status: partial`, with the benchmark's `stopped_early`). A stage still running GRACE_S seconds
later is stopped (`status: timeout`), so the whole run ends within the sum of budgets and graces
(8 minutes). A stage that fails records its error (`status: error`) and the next one runs. Exit
status: 0 when no stage failed or timed out, 1 otherwise (the JSON is written either way), 2 for
bad arguments (`error:` line, nothing written).
"""

from __future__ import annotations

import datetime as dt
import gc
import importlib
import importlib.util
import inspect
import json
import os
import platform
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ignav.bench.budget import Budget
from ignav.errors import IgnavError

# The paper's encoder with seeded random weights; encoder.dtype stays `auto` (bf16 on CUDA).
VITB = ["encoder=dinov2_vitb14_reg", "encoder.pretrained=false"]
TINY = ["encoder=tiny"]
GRACE_S = 20.0  # after a stage's budget, how long it may run on before it is stopped
OUT_NAME = "ignav_bench_all.json"


@dataclass(frozen=True)
class Stage:
    """One benchmark of the run: `ignav.bench.<name>.run(**kwargs)` within `budget_s` seconds.

    `kwargs(tiny)` gives its stage-specific arguments; `quick`, `tiny`, `device` and `budget` are
    passed as well where its run() takes them. `headline` maps summary keys to result keys."""

    name: str
    budget_s: float
    kwargs: Callable[[bool], dict] = field(default=lambda tiny: {})
    headline: dict[str, str] = field(default_factory=dict)


STAGES = (
    Stage(
        "features",
        90,
        lambda tiny: {"overrides": TINY if tiny else VITB},
        {"features_images_per_s": "job_images_per_s"},
    ),
    Stage(
        "train",
        90,
        lambda tiny: {"encoder": "tiny" if tiny else "dinov2_vitb14_reg"},
        {"train_steps_per_s": "cached_steps_per_s", "train_batch": "batch"},
    ),
    Stage(
        "rollout",
        120,
        lambda tiny: {"encoders": {"tiny": TINY} if tiny else {"tiny": TINY, "vitb": VITB}},
        {"rollout_batch_speedup": "batch_speedup", "rollout_batch_sizes": "batch_sizes"},
    ),
    Stage("localize", 60, headline={"localize_pairs_per_s": "pairs_per_s"}),
)


class StageTimeoutError(Exception):
    """A stage ran past its budget and grace."""


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parents[2],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def environment() -> dict:
    """Where the figures come from: device, library versions, the dtype `auto` picks."""
    import torch

    from ignav.models.encoder import resolve_dtype

    cuda = torch.cuda.is_available()
    env = {
        "device": "cuda" if cuda else "cpu",
        "device_name": torch.cuda.get_device_name(0) if cuda else _cpu_name(),
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "cudnn": torch.backends.cudnn.version() if cuda else None,
        "encoder_dtype_auto": resolve_dtype("auto"),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "ignav_commit": _commit(),
    }
    if cuda:
        env["gpu_memory_gib"] = torch.cuda.get_device_properties(0).total_memory / 2**30
    return env


def _raise_timeout(signum, frame):
    raise StageTimeoutError


def _call(fn: Callable[[], dict], cap_s: float) -> dict:
    """fn() stopped by StageTimeoutError after cap_s seconds (a SIGALRM; main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return fn()
    previous = signal.signal(signal.SIGALRM, _raise_timeout)
    signal.setitimer(signal.ITIMER_REAL, max(cap_s, 0.001))
    try:
        return fn()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_stage(stage: Stage, tiny: bool, device: str, budget_s: float | None = None) -> dict:
    """One stage's record: status (ok, partial, error, timeout, skipped), seconds, result or
    error. Never raises for the stage's own failures."""
    import torch

    budget_s = stage.budget_s if budget_s is None else budget_s
    record: dict = {"budget_s": budget_s}
    module_name = f"ignav.bench.{stage.name}"
    if importlib.util.find_spec(module_name) is None:
        return {**record, "status": "skipped", "reason": f"{module_name} is not in this checkout"}
    threads = torch.get_num_threads()
    budget = Budget(budget_s)
    try:
        module = importlib.import_module(module_name)
        offered = {"quick": tiny, "tiny": tiny, "device": device, "budget": budget}
        offered.update(stage.kwargs(tiny))
        accepted = inspect.signature(module.run).parameters
        kwargs = {k: v for k, v in offered.items() if k in accepted}
        result = _call(lambda: module.run(**kwargs), budget_s + GRACE_S)
        stopped = isinstance(result, dict) and result.get("stopped_early")
        record.update(status="partial" if stopped else "ok", result=result)
    except StageTimeoutError:
        record.update(
            status="timeout",
            error=f"stopped after its budget of {budget_s:g} s and {GRACE_S:g} s more",
        )
    except Exception as err:  # a failed stage is recorded and the next one runs
        record.update(
            status="error",
            error=f"{type(err).__name__}: {err}",
            traceback=traceback.format_exc(limit=8)[-4000:],
        )
    finally:
        torch.set_num_threads(threads)  # benchmarks set their own thread counts
        gc.collect()
        if torch.cuda.is_available():
            torch.cuda.empty_cache()
    record["seconds"] = budget.elapsed()
    if record["status"] in ("ok", "partial"):
        record["headline"] = {k: record["result"].get(v) for k, v in stage.headline.items()}
    return record


def _write(path: Path, report: dict) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(report, indent=1))
    tmp.replace(path)


def select(names: str | None) -> tuple[Stage, ...]:
    """The stages named (comma-separated, in the run's order), or all of them."""
    if names is None:
        return STAGES
    wanted = [n for n in names.split(",") if n]
    known = [s.name for s in STAGES]
    unknown = [n for n in wanted if n not in known]
    if unknown or not wanted:
        raise IgnavError(f"--stages {names!r}: choose from {','.join(known)}")
    return tuple(s for s in STAGES if s.name in wanted)


def out_path(out: str | None) -> Path | None:
    """--out, else $OUT/ignav_bench_all.json where OUT is set; its folder must exist."""
    if out is None:
        if not os.environ.get("OUT"):
            return None
        out = str(Path(os.environ["OUT"]) / OUT_NAME)
    path = Path(out)
    if not path.parent.is_dir():
        raise IgnavError(f"--out {out}: folder {path.parent} does not exist")
    if path.is_dir():
        raise IgnavError(f"--out {out} is a folder; name a .json file")
    return path


def run_all(
    stages: tuple[Stage, ...] = STAGES,
    tiny: bool = False,
    out: Path | None = None,
    command: str = "",
    budgets: dict[str, float] | None = None,
    log=sys.stderr,
) -> dict:
    """Run `stages` in order; return the report (also written to `out` after every stage)."""
    import torch

    start = time.monotonic()
    device = "cuda" if torch.cuda.is_available() else "cpu"
    report: dict = {
        "benchmark": "ignav.bench all",
        "command": command,
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "tiny": tiny,
        "environment": environment(),
        "grace_s": GRACE_S,
        "stages": {},
        "summary": {},
    }
    for stage in stages:
        print(f"ignav.bench all: {stage.name} ...", file=log, flush=True)
        record = run_stage(stage, tiny, device, (budgets or {}).get(stage.name))
        report["stages"][stage.name] = record
        report["summary"].update(record.get("headline", {}))
        report["total_s"] = time.monotonic() - start
        why = record.get("error") or record.get("reason") or ""
        print(
            f"ignav.bench all: {stage.name} {record['status']} in {record.get('seconds', 0):.1f} s"
            + (f" ({why})" if why else ""),
            file=log,
            flush=True,
        )
        if out is not None:
            _write(out, report)
    report["total_s"] = time.monotonic() - start
    if out is not None:
        _write(out, report)
    return report


def failed(report: dict) -> bool:
    return any(r["status"] in ("error", "timeout") for r in report["stages"].values())
