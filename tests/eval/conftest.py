"""Eval-test fixtures (the fakes they build live in eval_fixtures.py)."""

from __future__ import annotations

import pytest
from eval_fixtures import TinyModule, make_fake_episodes


@pytest.fixture
def fake_episodes():
    return make_fake_episodes(12)


@pytest.fixture
def tiny_module():
    return TinyModule()


@pytest.fixture(autouse=True)
def _one_thread_for_eval_tests(one_torch_thread):
    """Every eval test runs on one torch thread (tests/conftest.py)."""
