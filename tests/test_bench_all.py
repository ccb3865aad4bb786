"""`python -m ignav.bench all`: one JSON report; a failed, absent, slow or over-budget stage is
recorded and the others still run; bad arguments write nothing."""

from __future__ import annotations

import importlib.machinery
import json
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from ignav.bench import suite
from ignav.bench.__main__ import main

ROOT = Path(__file__).resolve().parents[1]
ENV_KEYS = {"device", "device_name", "torch", "cuda", "encoder_dtype_auto", "python"}


def _fake_bench(monkeypatch, name: str, run) -> suite.Stage:
    """A benchmark module `ignav.bench.<name>` whose run() is `run`, and a stage for it."""
    module = types.ModuleType(f"ignav.bench.{name}")
    module.__spec__ = importlib.machinery.ModuleSpec(module.__name__, None)
    module.run = run
    monkeypatch.setitem(sys.modules, module.__name__, module)
    return suite.Stage(name, 5, headline={f"{name}_value": "value"})


def test_a_failed_absent_or_slow_stage_is_recorded_and_the_others_run(monkeypatch, tmp_path):
    monkeypatch.setattr(suite, "GRACE_S", 0.3)
    failing = _fake_bench(monkeypatch, "fails", lambda quick: 1 / 0)
    slow = _fake_bench(monkeypatch, "hangs", lambda: time.sleep(30))
    seen = {}

    def fine(quick, tiny, device, budget):  # offered arguments are passed where run() takes them
        seen.update(quick=quick, tiny=tiny, device=device, budget=budget.seconds)
        return {"value": 3.5, "stopped_early": "budget spent"} if budget.over() else {"value": 3.5}

    ok = _fake_bench(monkeypatch, "fine", fine)
    absent = suite.Stage("not_a_bench", 5)
    out = tmp_path / "report.json"
    stages = (failing, slow, absent, ok)
    t0 = time.monotonic()
    report = suite.run_all(stages, tiny=True, out=out, command="cmd", budgets={"hangs": 0.1})
    assert time.monotonic() - t0 < 10  # the sleeping stage was stopped at budget + grace
    assert json.loads(out.read_text()) == report
    assert not out.with_name(out.name + ".part").exists()
    assert set(report["environment"]) >= ENV_KEYS and report["command"] == "cmd"
    assert report["tiny"] is True and report["date"].endswith("+00:00")
    st = report["stages"]
    assert list(st) == ["fails", "hangs", "not_a_bench", "fine"]
    assert st["fails"]["status"] == "error"
    assert st["fails"]["error"] == "ZeroDivisionError: division by zero"
    assert "1 / 0" in st["fails"]["traceback"]
    assert st["hangs"]["status"] == "timeout" and "budget of 0.1 s" in st["hangs"]["error"]
    assert st["not_a_bench"]["status"] == "skipped"
    assert "ignav.bench.not_a_bench is not in this checkout" in st["not_a_bench"]["reason"]
    assert st["fine"]["status"] == "ok" and st["fine"]["result"] == {"value": 3.5}
    assert seen == {"quick": True, "tiny": True, "device": "cpu", "budget": 5.0}
    assert report["summary"] == {"fine_value": 3.5}
    assert suite.failed(report)
    # A stage that spends its budget reports what it measured as partial, not as a failure.
    report = suite.run_all((ok,), budgets={"fine": 0.0})
    assert report["stages"]["fine"]["status"] == "partial" and not suite.failed(report)
    assert report["summary"] == {"fine_value": 3.5}


def test_the_stages_fit_eight_minutes_and_a_missing_module_is_skipped_with_its_reason():
    assert [s.name for s in suite.STAGES] == ["features", "train", "rollout", "localize"]
    # Every stage stopped at its budget + grace: the whole run ends within 8 minutes.
    assert sum(s.budget_s + suite.GRACE_S for s in suite.STAGES) <= 8 * 60 - 30
    assert all(importlib.util.find_spec(f"ignav.bench.{s.name}") for s in suite.STAGES)
    # a stage whose module a checkout lacks is skipped, not an error
    record = suite.run_stage(suite.Stage("nowhere", 1.0), tiny=True, device="cpu")
    assert record["status"] == "skipped" and "ignav.bench.nowhere" in record["reason"]


def test_rollout_over_budget_keeps_its_first_measurement():
    stage = next(s for s in suite.STAGES if s.name == "rollout")
    record = suite.run_stage(stage, tiny=True, device="cpu", budget_s=0.0)
    assert record["status"] == "partial", record.get("error")
    result = record["result"]
    assert list(result["tiny_steps_per_s"]) == ["1"] and result["tiny_steps_per_s"]["1"] > 0
    assert result["stopped_early"] == "budget spent before tiny at 2 envs"
    assert record["headline"] == {"rollout_batch_speedup": None, "rollout_batch_sizes": [1, 2]}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--stages", "train,bogus"], "--stages 'train,bogus': choose from features,train"),
        (["--out", "{tmp}/missing/r.json"], "does not exist"),
        (["--quick"], "takes --tiny, not --quick"),
    ],
)
def test_bad_arguments_refuse_in_one_line_and_write_nothing(tmp_path, capsys, args, message):
    args = [a.format(tmp=tmp_path) for a in args]
    with pytest.raises(SystemExit) as err:
        code = main(["all", "--tiny", *args])
        raise SystemExit(code)
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit) as err:
        main(["train", "--tiny"])  # --tiny/--out/--stages are `all` options
    assert err.value.code == 2


@pytest.mark.slow  # the whole tiny run in a fresh interpreter: ~20 s on a 2-core CPU
def test_tiny_run_from_the_command_line_writes_one_json(tmp_path):
    env = {**__import__("os").environ, "OUT": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-m", "ignav.bench", "all", "--tiny", "--json"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    written = json.loads((tmp_path / suite.OUT_NAME).read_text())
    assert json.loads(proc.stdout) == written
    assert written["command"] == "python -m ignav.bench all --tiny --json"
    st = written["stages"]
    assert list(st) == ["features", "train", "rollout", "localize"]
    assert all(st[s]["status"] == "ok" for s in ("features", "train", "rollout")), st
    assert st["localize"]["status"] in ("ok", "skipped")
    summary = written["summary"]
    assert summary["features_images_per_s"] > 0 and summary["train_steps_per_s"] > 0
    assert summary["rollout_batch_sizes"] == [1, 2] and summary["rollout_batch_speedup"] > 0
    assert summary["train_batch"] == 16
    assert st["features"]["result"]["encoder"].startswith("tiny.")
    assert st["train"]["result"]["encoder"] == "tiny"


def test_the_tracking_bench_times_rollouts_with_and_without_the_localiser():
    from ignav.bench import tracking

    result = tracking.run(quick=True, batch=2)
    assert result["batch"] == 2
    assert result["steps_per_s_without_localizer"] > 0 and result["steps_per_s_with_localizer"] > 0
    assert result["ratio"] == pytest.approx(
        result["steps_per_s_with_localizer"] / result["steps_per_s_without_localizer"]
    )
