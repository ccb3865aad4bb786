"""Training a GCBC policy (cached features, or end to end), then testing it offline: the library of
`python -m ignav.train`, `python -m ignav.features` and `ignav.dagger`'s rounds.

- `run(cfg)`: fit and test as configured; with `build_data`, the dataset's missing stores and
  feature caches are built first (`ensure_data`: collect + features, the quickstart). It prints
  where the run directory, checkpoint, tables and plots are, with the test accuracy next to that of
  a constant predictor (the train split's most frequent expert action).
- `feature_job(cfg)`: the configured encoder's features for the stores of `ignav.features`.
- `init_weights(model, ckpt)`: start from a checkpoint's policy weights (a fine-tune).
- `make_datamodule(cfg.datamodule, ...)`: the training windows; with `datamodule.in_view_probe`,
  the probe's in-view bits of every split's frames are computed here and handed to the
  datamodule as data (`probe_frame_bits`).

Resume (`resume_config`): `ckpt_path=<run>/checkpoints/last.ckpt` reloads the run's resolved
config (command-line `key=value` overrides still apply, config-group changes are refused), writes
into the same run directory, continues the same W&B run (id in `<run>/wandb_id.txt`) and the same
epoch count.
"""

from __future__ import annotations

from pathlib import Path

from hydra import compose
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf, open_dict

from ignav.errors import IgnavError
from ignav.report.hint import report_command
from ignav.task import CAMERA_INPUTS, SPLITS
from ignav.utils.console import quiet_lightning
from ignav.utils.instantiate import (
    check_trainer_config,
    instantiate,
    is_rank_zero,
    logged_config,
    make_callbacks,
    make_loggers,
)

GROUPS = (
    "paths", "sim", "data", "datamodule", "encoder", "model", "callbacks", "logger", "trainer", "eval",
    "goal",
)  # fmt: skip


def resume_config(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """The run's own config for ckpt_path, with the command line's key=value overrides applied."""
    from ignav.eval.checkpoints import read_checkpoint, resolve_checkpoint

    ckpt = Path(cfg.ckpt_path).expanduser().resolve()
    if ckpt.is_dir():
        # A run directory: training resumes from its last epoch; testing only (train=false) uses
        # the checkpoint evaluate would (the best one its offline test used).
        ckpt = (
            ckpt / "checkpoints" / "last.ckpt"
            if cfg.get("train", True)
            else resolve_checkpoint(ckpt)
        )
    if not ckpt.is_file():
        raise IgnavError(f"ckpt_path={cfg.ckpt_path}: no such checkpoint file")
    read_checkpoint(ckpt)  # one clear line for a file that is not a checkpoint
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
    if "resume_ckpt" in base:
        base.resume_ckpt = str(ckpt)
    return base


def ensure_data(cfg: DictConfig, encoder) -> None:
    """Build the dataset's missing split stores and the encoder's missing feature caches."""
    from ignav.data.collection import collect_split
    from ignav.data.features_cache import feature_keys
    from ignav.data.featurize import build_features
    from ignav.data.store import TrajectoryStore

    data_dir = Path(cfg.data.dir)
    missing = [s for s in SPLITS if not (data_dir / f"{s}.zarr").exists()]
    if missing:
        print(
            f"ignav.train: building the {cfg.data.name} dataset ({', '.join(missing)}) in {data_dir}"
        )
        collect_cfg = compose(config_name="collect")
        with open_dict(collect_cfg):
            for group in ("paths", "sim", "data"):
                collect_cfg[group] = OmegaConf.create(
                    OmegaConf.to_container(cfg[group], resolve=True)
                )
            collect_cfg.verbose = bool(cfg.get("verbose"))  # the summary tables, or one line
        for split in missing:
            collect_split(collect_cfg, split)
    if cfg.datamodule.get("source") == "images":
        return  # batches of images: no feature cache to build
    for split in SPLITS:
        path = data_dir / f"{split}.zarr"
        if encoder.key not in feature_keys(TrajectoryStore.open(path)):
            print(f"ignav.train: caching {encoder.name} features for {path}")
            build_features(path, encoder, int(cfg.get("features_batch_size", 64)))


def init_weights(
    model, ckpt_path, key: str = "init_weights",
    fix: str = "use a checkpoint of the same model.* settings",
) -> None:  # fmt: skip
    """Start from the policy weights of a checkpoint (a fine-tune: fresh optimiser, epoch 0).
    `key` and `fix` name the setting and the remedy in the error of a checkpoint that does not fit
    (ignav.dagger checks its round-0 checkpoint with them)."""
    from ignav.eval.checkpoints import read_checkpoint, resolve_checkpoint

    path = resolve_checkpoint(ckpt_path)
    state = read_checkpoint(path).get("state_dict")
    if not isinstance(state, dict):
        raise IgnavError(f"{key}={ckpt_path}: {path} holds no model weights (state_dict)")
    try:
        missing, unexpected = model.load_state_dict(state, strict=False)
        why = "; ".join(
            f"{what} {', '.join(keys[:2])}{' ...' if len(keys) > 2 else ''}"
            for what, keys in (("missing", missing), ("unexpected", unexpected))
            if keys
        )
    except RuntimeError as err:  # a tensor of another shape: name it (the message's 2nd line)
        lines = [line.strip() for line in str(err).strip().splitlines() if line.strip()]
        why = lines[1] if len(lines) > 1 else lines[0]
    if why:
        raise IgnavError(
            f"{key}={ckpt_path}: {path} does not fit the configured model ({why}); {fix}"
        )


def run(cfg: DictConfig) -> dict:
    """Fit and test as configured; return the figures and paths the run produced."""
    # Deferred: torch and Lightning take seconds to import, and `--help` / `--cfg` need neither.
    import lightning as L
    import torch

    from ignav.config_schema import validate_app
    from ignav.eval.eval_sweep import eval_sweep_jobs, job_configs, run_eval_sweep
    from ignav.models.module import trainable_source_error

    if cfg.encoder.get("trainable", False) and cfg.datamodule.get("source") != "images":
        raise IgnavError(trainable_source_error())  # before anything is built or written
    # An experiment that sweeps only eval.* (ablate_topk): train once, then evaluate at each value.
    # test=false skips it with the offline test.
    sweep_jobs = eval_sweep_jobs(HydraConfig.get()) if HydraConfig.initialized() else []
    # (ignav.dagger's rounds call run() inside its own app: its sweeps are not this one's.)
    sweep_jobs = sweep_jobs if cfg.get("test", True) and cfg.get("task_name") == "train" else []
    if sweep_jobs:
        # Bad swept values are refused before training (the evaluate schema on each job).
        for job_cfg in job_configs(cfg, sweep_jobs, None, Path(".")):
            validate_app(job_cfg, "evaluate")
    quiet_lightning()
    run_dir = Path(cfg.paths.output_dir)
    if is_rank_zero():
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    model = instantiate(cfg.model)
    if cfg.get("init_weights"):
        init_weights(model, cfg.init_weights)
    if cfg.get("build_data", False) and is_rank_zero():
        ensure_data(cfg, model.encoder)
    # The windows carry the extra per-step inputs the model was built for (model.inputs), and the
    # goal-distance head's targets when it has one.
    kw = {"goal_distance": True} if model.distance_weight > 0 else {}
    if set(CAMERA_INPUTS) & set(model.inputs):  # the localiser's settings, checked again online
        model.hparams["localizer_key"] = localizer_key(model.localizer)
    datamodule = make_datamodule(
        cfg.datamodule,
        encoder_key=model.encoder.key,
        inputs=list(model.inputs),
        localizer=model.localizer,
        **kw,
    )
    callbacks = make_callbacks(cfg.get("callbacks"))
    loggers = make_loggers(
        cfg.get("logger"), run_dir, job_type=cfg.get("task_name"), config=logged_config(cfg),
        verbose=bool(cfg.get("verbose")),
    )  # fmt: skip
    check_trainer_config(cfg.trainer)
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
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
            # Lightning's metric table only with verbose=true: the summary below and the test
            # tables (test_accuracy.md) hold the same figures.
            trainer.test(
                model,
                datamodule=datamodule,
                ckpt_path=best or None,
                verbose=bool(cfg.get("verbose")),
            )
            result["test_acc"] = float(trainer.callback_metrics["test/acc"])
            result["test_metrics"] = {k: float(v) for k, v in trainer.callback_metrics.items()}
            result["constant_acc"] = datamodule.constant_baseline()
            for cb in callbacks:
                result.update(getattr(cb, "files", {}))
    finally:
        if any(type(lg).__name__ == "WandbLogger" for lg in loggers):
            import wandb  # deferred: a slow import, needed only when W&B logs

            wandb.finish()
    if sweep_jobs and trainer.is_global_zero:
        ckpt = result.get("best_ckpt") or result.get("last_ckpt") or cfg.get("ckpt_path")
        result["eval_sweep_md"] = run_eval_sweep(cfg, sweep_jobs, ckpt, run_dir)
    if trainer.is_global_zero:
        _print_summary(result)
    return result


def _print_summary(result: dict) -> None:
    print("\nignav.train finished")
    print(f"  run directory : {result['run_dir']}")
    for key, label in (("best_ckpt", "best checkpoint"), ("last_ckpt", "last checkpoint")):
        if result.get(key):
            print(f"  {label:<14}: {result[key]}")
    for key in (
        "accuracy_md",
        "accuracy_csv",
        "window_png",
        "window_csv",
        "confusion_md",
        "confusion_csv",
        "eval_sweep_md",
    ):
        if result.get(key):
            print(f"  {key:<14}: {result[key]}")
    if "test_acc" in result:
        print(
            f"  test accuracy : {100 * result['test_acc']:.1f}% (constant-action predictor: "
            f"{100 * result['constant_acc']:.1f}%)"
        )
    print(report_command(result["run_dir"]))


def feature_job(cfg: DictConfig) -> list[str]:
    """Build the configured encoder and cache its features for the selected split(s) or store
    (`ignav.features`); returns the feature key of each store."""
    from ignav.data.featurize import build_features, feature_stores, resolve_device
    from ignav.models.encoder import build_encoder

    stores = feature_stores(cfg)  # every store checked before the encoder is built
    encoder = build_encoder(cfg.encoder).to(resolve_device(cfg.device))
    keys = []
    for path in stores:
        keys.append(build_features(path, encoder, cfg.batch_size, bool(cfg.get("progress", True))))
        print(f"features {keys[-1]} ({encoder.dim} dims) cached in {path}")
    return keys


def make_datamodule(
    dm_cfg: DictConfig, encoder_key: str, inputs: list[str], localizer: str | None = None, **kwargs
):
    """The configured TrajectoryDataModule for a model's encoder key and inputs. With
    `datamodule.in_view_probe`, the in-view bit of `inputs=[goal_in_view]` (or `[goal_overlap]`)
    comes from that probe on each frame's cached features, every split, instead of the
    simulator: the bits are computed here (`probe_frame_bits`) and passed to the datamodule.
    With a camera input (`goal_estimate`, `goal_tracked`), each frame's rows come from what
    `localizer` (the model's `model.localizer`) says of its goal image and view
    (`camera_input_frames`; the localiser's answers are cached)."""
    dm_cfg = OmegaConf.create(OmegaConf.to_container(dm_cfg, resolve=True))
    probe = dm_cfg.pop("in_view_probe", None)
    if probe:
        kwargs["frame_bits"] = probe_frame_bits(
            probe, dm_cfg.dir, encoder_key, inputs, dm_cfg.get("source", "features")
        )
    camera = [n for n in inputs if n in CAMERA_INPUTS]
    if camera:
        kwargs["camera_rows"] = camera_input_frames(dm_cfg.dir, localizer, camera)
    return instantiate(dm_cfg, encoder_key=encoder_key, inputs=inputs, **kwargs)


def localizer_key(localizer: str) -> str:
    """The cache key of the named localiser's settings (ignav.localize.cache.settings_key)."""
    from ignav.localize import build_localizer
    from ignav.localize.cache import localizer_settings, settings_key

    return settings_key(localizer_settings(build_localizer(localizer)))


def camera_input_frames(data_dir, localizer: str | None, names) -> dict[str, dict]:
    """{split: {input: float32 [N, width]}}: the camera inputs `names` of every frame of each
    split's store under `data_dir`, from the named localiser's answers (ignav.localize.cache:
    computed once, then cached) and, for `goal_tracked`, its tracker along each episode."""
    from ignav.localize import build_localizer
    from ignav.localize.cache import frame_estimates
    from ignav.localize.inputs import frame_camera_rows

    if not localizer:
        raise IgnavError(f"model.inputs={list(names)} needs model.localizer (geometric or learned)")
    built = build_localizer(str(localizer))
    out = {}
    for split in SPLITS:
        path = Path(data_dir) / f"{split}.zarr"
        if path.exists():  # (a missing store is refused by the datamodule, naming its command)
            out[split] = frame_camera_rows(names, frame_estimates(path, built), path)
    return out


def probe_frame_bits(
    probe_dir, data_dir, encoder_key: str, inputs, source: str = "features"
) -> dict[str, dict[str, object]]:
    """{input: {split: bool [N]}}: the bits an in-view probe (`python -m ignav.eval.in_view_probe`,
    fitted on this encoder's features) gives each frame of the splits' stores under `data_dir`,
    for the one input it was fitted for. IgnavError (naming `datamodule.in_view_probe`) when
    the policy's inputs cannot take a probe's bit, for an image source, or for a probe of other
    features or another input (`ignav.models.in_view.load_probe`)."""
    from ignav.data.features_cache import load_features
    from ignav.data.store import TrajectoryStore
    from ignav.models.in_view import frame_bits, load_probe, probe_input, probe_inputs_problem

    problem = probe_inputs_problem(inputs) or (
        "it reads cached features, not images" if source == "images" else None
    )
    if problem:
        raise IgnavError(
            f"datamodule.in_view_probe: {problem}; train with model.inputs=[goal_in_view] (or "
            "[goal_overlap]) "
            "on cached features, or leave datamodule.in_view_probe=null"
        )
    probe, manifest = load_probe(probe_dir, encoder_key, "datamodule.in_view_probe", inputs=inputs)
    bits = {}
    for split in SPLITS:
        path = Path(data_dir) / f"{split}.zarr"
        if path.exists():  # (a missing store is refused by the datamodule, naming its command)
            store = TrajectoryStore.open(path)
            frames, goals = load_features(store, encoder_key)
            episode = store.read_frames("episode_index", 0, store.num_frames)
            bits[split] = frame_bits(probe, frames, goals, episode)
    return {probe_input(manifest): bits}
