"""Report-test fixtures: a results tree of fake runs (writers in report_fixtures.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from report_fixtures import write_eval_run, write_sweep, write_train_run


@pytest.fixture
def results_tree(tmp_path) -> Path:
    """A tree of every kind of input, in no particular layout."""
    root = tmp_path / "outputs"
    write_train_run(root / "train" / "deep" / "nested" / "run_a", T=4)
    write_train_run(root / "train" / "run_b", T=8)
    write_train_run(root / "train" / "run_interrupted", complete=False)
    write_eval_run(
        root / "evaluate" / "single", k=2, ckpt=str(root / "train/run_b/checkpoints/x.ckpt")
    )
    write_sweep(root / "old_layout_sweep", "sampling.k", extra=["data=smoke"])
    write_sweep(root / "new_layout_sweep", "eval.sampling.k", extra=["+experiment=ablate_topk"])
    (root / "empty").mkdir()
    return root
