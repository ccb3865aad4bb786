"""Shared test set-up: offline loggers, a headless plot backend, a shared numba cache."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def tiny_data_dir(tmp_path_factory) -> Path:
    """The smoke dataset (ignav.collect) with tiny-encoder features, built once per session."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from ignav.train import ensure_data

    root = tmp_path_factory.mktemp("tiny_data")
    conf = Path(__file__).parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[
                "experiment=smoke",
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
