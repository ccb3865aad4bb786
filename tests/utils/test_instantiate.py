"""Shared app helpers: the one W&B mode rule, the loggers it builds, the console without echoes."""

from __future__ import annotations

import logging
import socket

import pytest
from omegaconf import OmegaConf

from ignav.errors import IgnavError
from ignav.utils.console import quiet_lightning
from ignav.utils.instantiate import make_loggers, wandb_mode


def test_wandb_mode_is_the_offline_setting_alone():
    assert wandb_mode(True) == "offline" and wandb_mode("true") == "offline"
    assert wandb_mode(False) == "online" and wandb_mode("false") == "online"
    with pytest.raises(IgnavError, match=r"logger\.wandb\.offline='auto'"):
        wandb_mode("auto")


def test_default_wandb_logger_is_offline_without_network_or_anonymous(tmp_path, monkeypatch):
    def no_network(*args, **kwargs):
        raise AssertionError("W&B set-up probed the network")

    monkeypatch.setattr(socket, "create_connection", no_network)
    cfg = OmegaConf.load("conf/logger/wandb.yaml")
    cfg.wandb.save_dir = str(tmp_path)
    cfg = OmegaConf.merge(cfg, {"wandb": {"group": "g", "tags": ["g"]}})
    (logger,) = make_loggers(cfg, tmp_path, job_type="evaluate")
    init = logger._wandb_init
    assert init["mode"] == "offline" and init["job_type"] == "evaluate"
    assert "anonymous" not in init
    # The run id is kept in the run directory, so a second build (a resume) reuses it.
    assert init["id"] == (tmp_path / "wandb_id.txt").read_text().strip()
    (again,) = make_loggers(cfg, tmp_path)
    assert again._wandb_init["id"] == init["id"]


def test_lightning_lines_print_once_under_a_root_handler_and_adverts_are_dropped():
    import lightning.pytorch  # noqa: F401  (adds Lightning's own handlers)
    from lightning.pytorch.utilities.rank_zero import rank_zero_info

    records: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    root = logging.getLogger()
    handler = Collect()
    root.addHandler(handler)
    try:
        quiet_lightning()
        for name in ("lightning", "lightning.pytorch"):
            assert not [
                h for h in logging.getLogger(name).handlers if type(h) is logging.StreamHandler
            ]
        rank_zero_info("GPU available: False, used: False")
        rank_zero_info("💡 Tip: For seamless cloud logging ... try installing [litlogger]")
    finally:
        root.removeHandler(handler)
    assert records == ["GPU available: False, used: False"]
