"""Building configured objects for the apps: any `_target_`, the loggers (one W&B mode rule), callbacks.

W&B mode: `logger.wandb.offline` alone decides, and nothing probes the network. The default
(conf/logger/wandb.yaml) is `offline: true`: runs are written under the run directory and can be
uploaded later with `wandb sync`. `logger.wandb.offline=false` logs online (after `wandb login`).
A W&B run id is kept in `<run dir>/wandb_id.txt`, so a resumed training run continues its W&B run.
"""

from __future__ import annotations

import os
import secrets
import string
import types
import typing
from pathlib import Path

import hydra
from hydra.errors import InstantiationException
from omegaconf import DictConfig, OmegaConf

from ignav.errors import IgnavError
from ignav.report.wandb_panels import wandb_identity


def is_rank_zero() -> bool:
    """Whether this is the main process: Lightning's DDP launcher re-runs the app with ranks set,
    and under SLURM (`hydra/launcher=slurm`) every task runs the app, SLURM_PROCID its rank."""
    return all(
        os.environ.get(name, "0") == "0" for name in ("LOCAL_RANK", "NODE_RANK", "SLURM_PROCID")
    )


def instantiate(cfg, **kwargs):
    """hydra.utils.instantiate, with config errors turned into IgnavError (no traceback)."""
    try:
        return hydra.utils.instantiate(cfg, **kwargs)
    except InstantiationException as err:
        cause = err.__cause__
        while cause is not None:  # nested instantiations wrap the error once per level
            if isinstance(cause, IgnavError):
                raise cause from None
            cause = cause.__cause__
        raise IgnavError(str(err).replace("\n", " ")) from None


def make_callbacks(callbacks_cfg) -> list:
    """Every configured callback (entries without `_target_` are switched off)."""
    return [instantiate(c) for c in (callbacks_cfg or {}).values() if "_target_" in c]


def wandb_mode(offline) -> str:
    """The one W&B mode rule: `offline` true -> "offline", false -> "online"."""
    value = str(offline).lower()
    if value in ("true", "1"):
        return "offline"
    if value in ("false", "0"):
        return "online"
    raise IgnavError(
        f"logger.wandb.offline={offline!r}: choose true (the default: logged under the run "
        "directory, upload later with `wandb sync`) or false (online, after `wandb login`)"
    )


def _wandb_run_id(run_dir: Path) -> str:
    id_file = run_dir / "wandb_id.txt"
    if id_file.is_file():
        return id_file.read_text().strip()
    # W&B's id alphabet; from os.urandom, so seeding the run does not repeat ids.
    run_id = "".join(secrets.choice(string.ascii_lowercase + string.digits) for _ in range(8))
    if is_rank_zero():
        run_dir.mkdir(parents=True, exist_ok=True)
        id_file.write_text(run_id + "\n")
    return run_id


def _logger_cfgs(logger_cfg) -> list:
    if not logger_cfg:
        return []
    if "_target_" in logger_cfg:  # a single logger given directly
        return [logger_cfg]
    return [c for c in logger_cfg.values() if c and "_target_" in c]


def logged_config(cfg, **extra) -> dict:
    """The whole resolved run config a logger records (W&B's run config: data, encoder,
    datamodule, model, eval, seeds, trainer, ...), without Hydra's own node, plus `extra` keys."""
    out = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    out.pop("hydra", None)
    out.update(extra)
    return out


def make_loggers(
    logger_cfg, run_dir: str | os.PathLike, job_type: str | None = None,
    config: dict | None = None, verbose: bool = False,
) -> list:  # fmt: skip
    """Instantiate the configured loggers; W&B gets its mode, a job type, the run dir's run id and
    `config` (`logged_config`) as the run's config, so runs can be filtered and grouped by it.
    W&B prints its banner and end-of-run history only when `verbose`."""
    loggers = []
    for lcfg in _logger_cfgs(logger_cfg):
        kwargs = {}
        if str(lcfg._target_).endswith("WandbLogger"):
            # mode= goes straight to wandb.init, so the choice made here is the one W&B uses
            # (WandbLogger's offline= works through the WANDB_MODE environment variable instead).
            mode = wandb_mode(lcfg.get("offline", True))
            lcfg = OmegaConf.merge(lcfg, {"offline": False})
            kwargs = {"id": _wandb_run_id(Path(run_dir)), "resume": "allow", "mode": mode}
            if job_type:
                kwargs["job_type"] = job_type
            kwargs.update(wandb_identity(lcfg.get("group")))  # group: experiment (and sweep)
        logger = instantiate(lcfg, **kwargs)
        if type(logger).__name__ == "WandbLogger":
            # WandbLogger always passes anonymous= (None when unset) to wandb.init, which W&B now
            # answers with a deprecation warning on every run; the setting has no effect.
            logger._wandb_init.pop("anonymous", None)
            if config:
                logger._wandb_init["config"] = config  # wandb.init(config=...) on first use
            if not verbose:
                import wandb  # already imported by WandbLogger

                logger._wandb_init["settings"] = wandb.Settings(silent=True)
        loggers.append(logger)
    return loggers


def _accepts(hint, value) -> bool:
    """Whether `value` fits a (simple) type hint; anything not understood is accepted."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_accepts(h, value) for h in typing.get_args(hint))
    if origin is typing.Literal:
        return value in typing.get_args(hint)
    if hint is type(None):
        return value is None
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(hint, type) and hint in (int, str, bool):
        return isinstance(value, hint)
    return True


def check_trainer_config(trainer_cfg: DictConfig) -> None:
    """Refuse trainer values of the wrong type (Lightning would fail later with a bare assert)."""
    import lightning as L  # deferred: a slow import that evaluate, collect and features never need

    hints = typing.get_type_hints(L.Trainer.__init__)
    for key, value in trainer_cfg.items():
        if key.startswith("_") or key not in hints or OmegaConf.is_config(value):
            continue
        if not _accepts(hints[key], value):
            raise IgnavError(f"trainer.{key}={value!r} is not a valid value ({hints[key]})")
