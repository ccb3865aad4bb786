"""ignav.results.offline_results: a train run's offline test rows, read through the report's reader."""

from __future__ import annotations

import csv

import pytest
from report_fixtures import write_eval_run, write_train_run

from ignav.errors import IgnavError
from ignav.results import load_eval_run, offline_results


def test_a_finished_train_run_gives_its_test_accuracy_rows(tmp_path):
    run = write_train_run(tmp_path / "t", T=16)
    rows = offline_results(run)
    with open(run / "test_accuracy.csv", newline="") as f:
        written = list(csv.DictReader(f))
    assert [(r["path_type"], r["difficulty"]) for r in rows] == [
        (w["path_type"], w["difficulty"]) for w in written
    ]
    assert rows[-1]["path_type"] == "all" and rows[-1]["accuracy"] == pytest.approx(0.66)


def test_what_is_not_a_finished_train_run_is_refused(tmp_path):
    with pytest.raises(IgnavError, match=r"no test results yet \(test_accuracy\.csv\)"):
        offline_results(write_train_run(tmp_path / "t", complete=False))
    with pytest.raises(IgnavError, match=r"is an evaluate run: pass an ignav\.train run folder"):
        offline_results(write_eval_run(tmp_path / "e"))
    with pytest.raises(IgnavError, match=r"is a train run: pass an ignav\.evaluate run folder"):
        load_eval_run(write_train_run(tmp_path / "t2"))
    with pytest.raises(IgnavError, match="is not a folder"):
        offline_results(tmp_path / "missing")
