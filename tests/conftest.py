"""Shared test set-up: offline loggers, a headless plot backend, a shared numba cache."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import ignav.schema  # (the structured config groups, in the ConfigStore every composition reads)

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")
os.environ.setdefault("MPLBACKEND", "Agg")
if os.environ.get("PYTEST_XDIST_WORKER"):
    # pytest-xdist runs one worker per core (pyproject's addopts): each worker, and the apps its tests
    # start, computes on one thread, so the workers do not oversubscribe the cores.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")

if os.environ.get("IGNAV_TEST_ASSUME_AMX") == "1":
    # Run the suite in this process as on a CPU with AMX (encoder.dtype=auto then picks bf16), to
    # check that no test depends on the CPU model: IGNAV_TEST_ASSUME_AMX=1 python -m pytest
    import ignav.models.encoder

    ignav.models.encoder.cpu_has_amx = lambda: True


@pytest.fixture(autouse=True)
def _no_hydra_config_across_tests():
    """A test that composes with `return_hydra_config` or runs an app in process sets Hydra's
    HydraConfig singleton; unset it after each test, so `${hydra:...}` in a later test's config is
    unresolvable again, as it is in a fresh process."""
    yield
    from hydra.core.hydra_config import HydraConfig

    HydraConfig().cfg = None


@pytest.fixture(scope="session")
def tiny_data_dir(tmp_path_factory) -> Path:
    """The smoke dataset (ignav.collect) with tiny-encoder features, built once per session."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from ignav.training import ensure_data

    root = tmp_path_factory.mktemp("tiny_data")
    conf = Path(__file__).parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                "+experiment=smoke",
                f"paths.root_dir={root}",
                f"paths.output_dir={root}/out",
                f"paths.data_dir={root}",
            ],
        )
        ensure_data(cfg, instantiate(cfg.encoder))
    return Path(cfg.data.dir)


@pytest.fixture
def one_torch_thread():
    """Tiny models on busy shared cores run ~30x faster on one thread (no thread-sync stalls)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
