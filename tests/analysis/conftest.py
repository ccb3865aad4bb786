"""Analysis-test fixtures: the eval tests' fakes (tests/eval/eval_fixtures.py) and one torch thread."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "eval"))


@pytest.fixture(autouse=True)
def _one_thread_for_analysis_tests(one_torch_thread):
    """Every analysis test runs on one torch thread (tests/conftest.py)."""
