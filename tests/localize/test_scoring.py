"""Localiser scores against hand-computed cases, and the benchmark app end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from app_runner import run_app

from ignav.localize.base import GoalEstimate
from ignav.localize.scoring import (
    auc,
    band_rows,
    bearing_error_deg,
    choose_confidence_threshold,
    f1,
    false_alarms,
    right,
)


def _est(bearing, rng, conf, in_view=None):
    n = len(bearing)
    return GoalEstimate(
        in_view=np.asarray(in_view if in_view is not None else np.zeros(n), float),
        bearing=np.radians(np.asarray(bearing, float)),
        range=np.asarray(rng, float),
        confidence=np.asarray(conf, float),
        heading=np.zeros(n),
    )


def _truth(bearing, rng, overlap):
    n = len(bearing)
    return {
        "bearing": np.radians(np.asarray(bearing, float)),
        "range": np.asarray(rng, float),
        "overlap": np.asarray(overlap, float),
        "in_frustum": np.asarray(overlap, float) > 0,
        "facing_wall_m": np.full(n, 2.0),
        "blank_goal": np.zeros(n, bool),
    }


def test_auc_and_f1_by_hand():
    assert auc([0.1, 0.4, 0.35, 0.8], [0, 0, 1, 1]) == pytest.approx(0.75)
    assert auc([0.5, 0.5, 0.5, 0.5], [0, 1, 0, 1]) == pytest.approx(0.5)  # ties count half
    assert math.isnan(auc([0.1, 0.2], [1, 1]))
    assert f1([1, 1, 0, 0], [1, 0, 1, 0]) == pytest.approx(0.5)


def test_bearing_error_wraps_and_right_needs_bearing_and_range():
    est = _est([176, 10, 5, 5], [1.2, 1.0, 1.3, np.nan], [1, 1, 1, 0])
    truth = _truth([-176, -15, 0, 0], [1.0, 1.0, 1.0, 1.0], [1, 1, 1, 1])
    np.testing.assert_allclose(bearing_error_deg(est, truth), [8, 25, 5, 5], atol=1e-9)
    assert right(est, truth).tolist() == [True, False, False, False]


def test_the_confidence_threshold_is_the_smallest_that_is_precise_and_rarely_fires_on_nothing():
    # confidences 0.1 .. 0.9; pairs at 0.1-0.3 are wrong; one wrong, sharing-nothing pair at 0.2
    conf = np.array([0.1, 0.2, 0.3, 0.5, 0.6, 0.7, 0.8, 0.9])
    est = _est([40, 40, 40, 1, 1, 1, 1, 1], np.ones(8), conf)
    truth = _truth(np.zeros(8), np.ones(8), [1, 0, 1, 1, 1, 1, 1, 1])
    assert choose_confidence_threshold(est, truth) == pytest.approx(0.31)
    rows = {r["band"]: r for r in band_rows(est, truth, 0.0, 0.31)}
    assert rows["all"]["confident_n"] == 5 and rows["all"]["confident_precision"] == 1.0
    assert rows["overlap 0"]["confident"] == 0.0  # the false-alarm rate
    assert rows["overlap >= 0.25"]["bearing_within_10"] == pytest.approx(5 / 7)


def test_false_alarms_count_on_the_pairs_sharing_nothing_and_on_all_out_of_view():
    # overlaps 0, 0.1, 0.3, 0, 0.2; the third shares the goal view, so it is no false alarm
    est = _est(np.zeros(5), np.ones(5), [0.5, 0.5, 0.5, 0.1, 0.39])
    truth = _truth(np.zeros(5), np.ones(5), [0.0, 0.1, 0.3, 0.0, 0.2])
    assert false_alarms(est, truth, 0.4) == {"sharing_nothing": (1, 2), "out_of_view": (2, 4)}
    assert false_alarms(est, truth, 0.39)["out_of_view"] == (3, 4)  # from the threshold on


def _app(tmp_path, *args):
    return run_app(
        "ignav.analysis.localize", "data=smoke", "views_per_goal=1", "choose_views_per_goal=1",
        "progress=false", *args, cwd=tmp_path, env={"IGNAV_ROOT": str(tmp_path)},
    )  # fmt: skip


def test_the_benchmark_writes_its_tables_for_the_smoke_split(tmp_path):
    proc = _app(tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = (tmp_path / "outputs" / "localize" / "runs").iterdir()
    summary = json.loads((run / "summary.json").read_text())
    assert summary["pairs"] == 6 and summary["chosen_on"]["pairs"] == 6  # 6 goals, 1 view each
    assert summary["localizer"]["name"] == "geometric" and summary["pairs_per_s"] > 0
    assert summary["rows"][0]["band"] == "all"
    rows = {r["band"]: r for r in summary["rows"]}
    fired, nothing = summary["false_alarms"]["sharing_nothing"]  # the band's rate, as counts
    assert nothing == rows["overlap 0"]["n"] and fired == rows["overlap 0"]["confident_n"]
    assert "False alarms (confident answers):" in (run / "localize.md").read_text()
    for name in ("localize.md", "localize.csv", "pairs.csv", "localize.png"):
        assert (run / name).stat().st_size > 0
    assert len((run / "pairs.csv").read_text().splitlines()) == 7


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("split=tset",), "split must be one of train, val, test, got 'tset'"),
        (("localizer.camera.hfov_deg=70",), "the localiser assumes a 128x128 camera with hfov 70"),
        (
            ("+localizer.verify_mx=0.1",),
            "unknown localizer key 'verify_mx' (did you mean 'verify_max'?)",
        ),
    ],
)
def test_bad_settings_are_one_line_and_leave_no_run_folder(tmp_path, args, message):
    proc = _app(tmp_path, *args)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), proc.stderr[-2000:]
    assert not (tmp_path / "outputs").exists() or not any((tmp_path / "outputs").rglob("*.md"))
    runs = tmp_path / "outputs" / "localize" / "runs"
    assert not runs.exists() or not any(runs.iterdir())
