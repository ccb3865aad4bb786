"""Reporting an evaluation: the tables on the console, and metrics, tables and pictures to loggers."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ignav.eval.tables import csv_columns, full_markdown, table2_markdown
from ignav.report.wandb_panels import log_run_panels
from ignav.utils.instantiate import logged_config, make_loggers


def print_and_log(
    result: dict, logger_cfg, run_dir, title: str = "Online evaluation", job_type: str = "evaluate",
    config: dict | None = None, verbose: bool = False,
) -> None:  # fmt: skip
    """Print the tables and log metrics, tables and pictures to the configured loggers (`config`:
    the run config W&B records, `ignav.utils.instantiate.logged_config`)."""
    summaries = result["summaries"]
    print(full_markdown(summaries, title, result.get("notes") or ()))
    print(f"results: {result['files']['markdown'].parent}")
    for logger in make_loggers(
        logger_cfg, run_dir, job_type=job_type, config=config, verbose=verbose
    ):
        metrics = {}
        for label, rows in summaries.items():
            overall = rows[-1]
            for key in ("success", "spl", "soft_spl", "nrns_success", "distance_to_goal"):
                if not math.isnan(overall[key]):
                    metrics[f"online/{label}/{key}"] = overall[key]
        logger.log_metrics(metrics)
        logger.finalize("success")
        if type(logger).__name__ == "WandbLogger":
            _log_wandb(logger, result, table2_markdown(summaries))
            log_run_panels(logger.experiment, result["files"]["summary"].parent)
            import wandb  # deferred: a slow import, needed only when W&B logs

            wandb.finish()  # one W&B run per (multirun) job


def _log_wandb(logger, result: dict, markdown: str) -> None:
    import wandb  # deferred: a slow import, needed only when W&B logs

    table = wandb.Table(columns=csv_columns())
    for label, rows in result["summaries"].items():
        for r in rows:
            table.add_data(label, *[r[c] for c in csv_columns()[1:]])
    payload: dict[str, Any] = {
        "online/table": table,
        "online/table_md": wandb.Html(f"<pre>{markdown}</pre>"),
    }
    for p in result["pictures"].get("videos", []):
        payload[f"online/video/{Path(p).stem}"] = wandb.Video(p, format=Path(p).suffix[1:])
    for p in result["pictures"].get("paths", []):
        payload[f"online/path/{Path(p).stem}"] = wandb.Image(p)
    logger.experiment.log(payload)


TRAIN_CONFIG_KEYS = ("experiment_name", "seed", "data", "datamodule", "encoder", "model", "trainer")


def evaluate_config(cfg, result: dict) -> dict:
    """The W&B config of an evaluate run: its resolved config, the checkpoint of each learned
    agent (`checkpoint`: label -> file) and, under `train`, the training config of the first one
    (its run's config.yaml: data, datamodule, encoder, model, trainer, seed, experiment)."""
    from omegaconf import OmegaConf

    from ignav.eval.checkpoints import run_config_file

    ckpts = {s["label"]: s["checkpoint"] for s in result["agents_spec"] if s.get("checkpoint")}
    extra: dict[str, Any] = {"checkpoint": ckpts}
    saved = next((run_config_file(c) for c in ckpts.values() if run_config_file(c)), None)
    if saved is not None:
        train = OmegaConf.to_container(OmegaConf.load(saved), resolve=True)
        extra["train"] = {k: train[k] for k in TRAIN_CONFIG_KEYS if k in train}
    return logged_config(cfg, **extra)
