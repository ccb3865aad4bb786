"""`python -m ignav.train`: fit a GCBC policy on cached features, then test it offline.

Thin Hydra app over `run(cfg)`. With no arguments it is the quickstart: missing stores/features of
the configured dataset are built first (collect + features), then it trains, tests, and prints where
the run directory, checkpoint, tables and plots are, with the test accuracy next to that of a
constant predictor (the train split's most frequent expert action).

Resume: `ckpt_path=<run>/checkpoints/last.ckpt` reloads that run's own resolved config (command-line
`key=value` overrides still apply, config-group changes are refused), writes into the same run
directory, continues the same W&B run (id in `<run>/wandb_id.txt`) and the same epoch count.
"""

from __future__ import annotations

import os
import secrets
import socket
import string
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf, open_dict

from ignav.errors import IgnavError, exit_on_error
from ignav.report.hint import report_command

SPLITS = ("train", "val", "test")
GROUPS = ("paths", "sim", "data", "encoder", "model", "callbacks", "logger", "trainer", "eval")


def _run_dir(ckpt_path, default: str) -> str:
    """hydra.run.dir: a resumed checkpoint's own run directory, else the fresh default."""
    if ckpt_path in (None, "", "null"):
        return default
    run = Path(str(ckpt_path)).expanduser().resolve().parent.parent
    return str(run) if (run / "config.yaml").is_file() else default


def _output_subdir(ckpt_path, stamp: str) -> str:
    """hydra.output_subdir: a resume keeps the run's original .hydra/ files and adds its own."""
    fresh = _run_dir(ckpt_path, "") == ""
    return ".hydra" if fresh else f".hydra/resume-{stamp}"


OmegaConf.register_new_resolver("ignav_run_dir", _run_dir, replace=True)
OmegaConf.register_new_resolver("ignav_output_subdir", _output_subdir, replace=True)


def _is_rank_zero() -> bool:
    # Lightning's DDP launcher re-runs this script with LOCAL_RANK/NODE_RANK set in the children.
    return os.environ.get("LOCAL_RANK", "0") == "0" and os.environ.get("NODE_RANK", "0") == "0"


def _instantiate(cfg, **kwargs):
    """hydra.utils.instantiate, with config errors turned into IgnavError (no traceback)."""
    from hydra.errors import InstantiationException

    try:
        return hydra.utils.instantiate(cfg, **kwargs)
    except InstantiationException as err:
        cause = err.__cause__
        while cause is not None:  # nested instantiations wrap the error once per level
            if isinstance(cause, IgnavError):
                raise cause from None
            cause = cause.__cause__
        raise IgnavError(str(err).replace("\n", " ")) from None


def _accepts(hint, value) -> bool:
    """Whether `value` fits a (simple) type hint; anything not understood is accepted."""
    import types
    import typing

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
    import typing

    import lightning as L

    hints = typing.get_type_hints(L.Trainer.__init__)
    for key, value in trainer_cfg.items():
        if key.startswith("_") or key not in hints or OmegaConf.is_config(value):
            continue
        if not _accepts(hints[key], value):
            raise IgnavError(f"trainer.{key}={value!r} is not a valid value ({hints[key]})")


def resume_config(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """The run's own config for ckpt_path, with the command line's key=value overrides applied."""
    ckpt = Path(cfg.ckpt_path).expanduser().resolve()
    if not ckpt.is_file():
        raise IgnavError(f"ckpt_path={cfg.ckpt_path}: no such checkpoint file")
    saved = ckpt.parent.parent / "config.yaml"
    if not saved.is_file():
        return cfg  # a checkpoint outside a run directory: use the composed config as is
    base = OmegaConf.load(saved)
    for item in overrides:
        key, _, value = item.lstrip("+~").partition("=")
        if key == "ckpt_path" or key.startswith("hydra"):
            continue
        if key.split("/")[0] in (*GROUPS, "experiment") and "." not in key:
            raise IgnavError(
                f"cannot change config group `{item}` when resuming; a resumed run keeps the "
                f"config in {saved} (override single keys instead, e.g. trainer.max_epochs=30)"
            )
        base = OmegaConf.merge(base, OmegaConf.from_dotlist([f"{key}={value}"]))
    base.ckpt_path = str(ckpt)
    return base


def ensure_data(cfg: DictConfig, encoder) -> None:
    """Build the dataset's missing split stores and the encoder's missing feature caches."""
    from ignav.data.store import TrajectoryStore

    data_dir = Path(cfg.data.dir)
    missing = [s for s in SPLITS if not (data_dir / f"{s}.zarr").exists()]
    if missing:
        from hydra import compose

        from ignav.collect import collect_split

        print(
            f"ignav.train: building the {cfg.data.name} dataset ({', '.join(missing)}) in {data_dir}"
        )
        collect_cfg = compose(config_name="collect")
        with open_dict(collect_cfg):
            for group in ("paths", "sim", "data"):
                collect_cfg[group] = OmegaConf.create(
                    OmegaConf.to_container(cfg[group], resolve=True)
                )
        for split in missing:
            collect_split(collect_cfg, split)
    for split in SPLITS:
        path = data_dir / f"{split}.zarr"
        if encoder.key not in TrajectoryStore.open(path).feature_keys():
            from ignav.features import build_features

            print(f"ignav.train: caching {encoder.name} features for {path}")
            build_features(path, encoder, int(cfg.data.get("features_batch_size", 64)))


def _wandb_online() -> bool:
    """An API key is configured and the W&B server answers."""
    try:
        import wandb

        if not (os.environ.get("WANDB_API_KEY") or wandb.Api().api_key):
            return False
    except Exception:
        return False
    try:
        socket.create_connection(("api.wandb.ai", 443), timeout=2).close()
        return True
    except OSError:
        return False


def make_loggers(cfg: DictConfig, run_dir: Path) -> list:
    """Instantiate the configured loggers; W&B gets its mode and a run id kept in the run dir."""
    from ignav.report.wandb_panels import wandb_identity

    loggers = []
    for name, lcfg in (cfg.get("logger") or {}).items():
        if "_target_" not in lcfg:
            continue
        kwargs = {}
        if lcfg._target_.endswith("WandbLogger"):
            id_file = run_dir / "wandb_id.txt"
            if id_file.is_file():
                run_id = id_file.read_text().strip()
            else:
                # W&B's id alphabet; from os.urandom, so seeding the run does not repeat ids.
                run_id = "".join(
                    secrets.choice(string.ascii_lowercase + string.digits) for _ in range(8)
                )
                if _is_rank_zero():
                    run_dir.mkdir(parents=True, exist_ok=True)
                    id_file.write_text(run_id + "\n")
            offline = lcfg.get("offline", "auto")
            if str(offline) == "auto":
                offline = os.environ.get("WANDB_MODE") == "offline" or not _wandb_online()
            # mode= goes straight to wandb.init, so the choice made here is the one W&B uses
            # (WandbLogger's offline= works through the WANDB_MODE environment variable instead).
            lcfg = OmegaConf.merge(lcfg, {"offline": False})
            mode = "offline" if str(offline).lower() in ("true", "1") else "online"
            kwargs = {"id": run_id, "resume": "allow", "mode": mode}
            kwargs.update(wandb_identity(cfg.get("experiment_name")))  # group: experiment, sweep
        loggers.append(_instantiate(lcfg, **kwargs))
        del name
    return loggers


def run(cfg: DictConfig) -> dict:
    """Fit and test as configured; return the figures and paths the run produced."""
    import lightning as L

    run_dir = Path(cfg.paths.output_dir)
    if _is_rank_zero():
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    if cfg.get("torch_threads"):
        import torch

        torch.set_num_threads(int(cfg.torch_threads))
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    model = _instantiate(cfg.model)
    if cfg.data.get("build", False) and _is_rank_zero():
        ensure_data(cfg, model.encoder)
    datamodule = _instantiate(cfg.data.datamodule, encoder_key=model.encoder.key)
    callbacks = [_instantiate(c) for c in (cfg.get("callbacks") or {}).values() if "_target_" in c]
    loggers = make_loggers(cfg, run_dir)
    check_trainer_config(cfg.trainer)
    trainer = _instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    result: dict = {"run_dir": run_dir}
    try:
        if cfg.get("train", True):
            trainer.fit(model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
            result["train_metrics"] = {k: float(v) for k, v in trainer.callback_metrics.items()}
        for ckpt in trainer.checkpoint_callbacks:
            # The monitored callback keeps the best epoch; the monitor-less one the latest.
            key = "best_ckpt" if ckpt.monitor else "last_ckpt"
            result.setdefault(key, getattr(ckpt, "best_model_path", "") or None)
        if cfg.get("test", True):
            best = result.get("best_ckpt") if cfg.get("train", True) else cfg.get("ckpt_path")
            trainer.test(model, datamodule=datamodule, ckpt_path=best or None)
            result["test_acc"] = float(trainer.callback_metrics["test/acc"])
            result["test_metrics"] = {k: float(v) for k, v in trainer.callback_metrics.items()}
            result["constant_acc"] = datamodule.constant_baseline()
            for cb in callbacks:
                result.update(getattr(cb, "files", {}))
    finally:
        if any(type(lg).__name__ == "WandbLogger" for lg in loggers):
            import wandb

            wandb.finish()
    if trainer.is_global_zero:
        _print_summary(result)
    return result


def _print_summary(result: dict) -> None:
    print("\nignav.train finished")
    print(f"  run directory : {result['run_dir']}")
    for key, label in (("best_ckpt", "best checkpoint"), ("last_ckpt", "last checkpoint")):
        if result.get(key):
            print(f"  {label:<14}: {result[key]}")
    for key in ("accuracy_md", "accuracy_csv", "window_png", "window_csv", "confusion_md"):
        if result.get(key):
            print(f"  {key:<14}: {result[key]}")
    if "test_acc" in result:
        print(
            f"  test accuracy : {100 * result['test_acc']:.1f}% (constant-action predictor: "
            f"{100 * result['constant_acc']:.1f}%)"
        )
    print(report_command(result["run_dir"]))


@hydra.main(version_base="1.3", config_path="../conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    """Hydra entry point."""
    with exit_on_error():
        if cfg.get("ckpt_path"):
            from hydra.core.hydra_config import HydraConfig

            cfg = resume_config(cfg, list(HydraConfig.get().overrides.task))
        result = run(cfg)
        return result.get("test_acc")


def _accept_plus_experiment(argv: list[str]) -> list[str]:
    """Let `+experiment=x` mean `experiment=x` (the defaults list already holds `experiment: null`)."""
    return [a[1:] if a.startswith("+experiment=") else a for a in argv]


if __name__ == "__main__":
    import sys

    sys.argv = _accept_plus_experiment(sys.argv)
    main()
