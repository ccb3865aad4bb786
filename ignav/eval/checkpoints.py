"""Checkpoints of `python -m ignav.train` for evaluation: which file, and the model rebuilt from it.

A run directory resolves to the checkpoint its offline test used (the monitored best recorded in
`last.ckpt`, else `last.ckpt`). Each checkpoint file is read once: the resolved file's contents
are kept and the model is rebuilt from them, from the checkpoint's own hyper-parameters (never from
the evaluate config).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path

import torch
from omegaconf import OmegaConf

from ignav.errors import IgnavError
from ignav.models.module import GCBCModule

log = logging.getLogger(__name__)


def read_checkpoint(path: Path) -> dict:
    """The checkpoint's contents (IgnavError naming the file if it is not a PyTorch checkpoint)."""
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise IgnavError(f"{path} is not a PyTorch checkpoint ({type(err).__name__})") from None


def _resolve(ckpt_path) -> tuple[Path, dict | None]:
    """(the .ckpt to use, its contents when resolving had to read it already)."""
    if not ckpt_path:
        raise IgnavError(
            "agent=learned needs ckpt_path=<run dir or .ckpt file> (or agent=expert / agent=random)"
        )
    p = Path(str(ckpt_path))
    loaded = None
    if p.is_dir():
        p, loaded = _best_or_last(p / "checkpoints")
    if not p.is_file():
        raise IgnavError(
            f"checkpoint {p} does not exist; pass ckpt_path=<run dir> or "
            "<run dir>/checkpoints/<epoch_NNN|last>.ckpt of a `python -m ignav.train` run"
        )
    return p, loaded


def _best_or_last(ckpt_dir: Path) -> tuple[Path, dict | None]:
    """The monitored (best) checkpoint recorded in last.ckpt, so online and offline use one model."""
    last = ckpt_dir / "last.ckpt"
    try:
        ckpt = torch.load(last, map_location="cpu", weights_only=False)
        callbacks = ckpt.get("callbacks", {})
    except Exception:
        return last, None  # missing or unreadable: _resolve / _read report it
    for state in callbacks.values():
        best = state.get("best_model_path") if state.get("monitor") else None
        # By file name inside this run's folder: the recorded path is absolute and a run may move.
        if best and (ckpt_dir / Path(best).name).is_file():
            return ckpt_dir / Path(best).name, None
    return last, ckpt


def resolve_checkpoint(ckpt_path) -> Path:
    """A .ckpt path from a checkpoint file, or from a run directory: the checkpoint its test used."""
    return _resolve(ckpt_path)[0]


def load_checkpoint(ckpt_path, device: str = "cpu") -> tuple[Path, GCBCModule]:
    """(resolved .ckpt path, the GCBCModule rebuilt from it in eval mode on `device`)."""
    path, ckpt = _resolve(ckpt_path)
    if ckpt is None:
        ckpt = read_checkpoint(path)
    state = ckpt.get("state_dict") if isinstance(ckpt, dict) else None
    hparams = ckpt.get("hyper_parameters") if isinstance(ckpt, dict) else None
    # GCBCModule saves its encoder/policy configs and T as hyper-parameters; nothing else does.
    if (
        not isinstance(state, dict)
        or not isinstance(hparams, Mapping)
        or not {"encoder", "policy", "context_length"} <= set(hparams)
        or not any(k.startswith("policy.") for k in state)
    ):
        raise IgnavError(
            f"{path} is not an ignav checkpoint (no GCBC policy weights and hyper-parameters); "
            "use a checkpoint written by `python -m ignav.train`"
        )
    try:
        # What LightningModule.load_from_checkpoint does, from the contents already in memory.
        module = GCBCModule(**hparams)
        module.on_load_checkpoint(ckpt)
        module.load_state_dict(state)
    except IgnavError:
        raise
    except Exception as err:
        raise IgnavError(f"{path} could not be rebuilt as an ignav model: {err}") from None
    return path, module.to(device).eval()


def load_learned_module(ckpt_path, device: str = "cpu") -> GCBCModule:
    """The GCBCModule of a checkpoint (file or run directory), in eval mode on `device`."""
    return load_checkpoint(ckpt_path, device)[1]


def module_datamodule(module: GCBCModule, data_dir):
    """The TrajectoryDataModule over `data_dir` that a loaded module reads: its encoder's cached
    features (images at the encoder's size for an end-to-end encoder), its context length T and
    the per-step inputs it was trained with."""
    from ignav.data.datamodule import TrajectoryDataModule

    e2e = module.encoder_trainable
    return TrajectoryDataModule(
        str(data_dir),
        module.encoder.key,
        context_length=int(module.context_length),
        inputs=list(module.inputs),
        source="images" if e2e else "features",
        image_size=int(module.encoder.image_size) if e2e else None,
    )


def pick_device(device: str) -> str:
    """`auto` -> cuda when available, else cpu."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return device


def run_config_file(ckpt_path) -> Path | None:
    """The resolved `config.yaml` of the train run a run directory or checkpoint belongs to."""
    p = Path(str(ckpt_path)).expanduser()
    saved = p / "config.yaml" if p.is_dir() else p.parent.parent / "config.yaml"
    return saved if saved.is_file() else None


def explicit_data(overrides) -> bool:
    """Whether the command line sets the dataset itself (`data=<name>` or any `data.*` key)."""
    keys = (str(o).lstrip("+~").partition("=")[0] for o in overrides or [])
    return any(k == "data" or k.startswith("data.") or k.startswith("data/") for k in keys)


def learned_checkpoints(cfg) -> list:
    """The checkpoints (run dirs or files) of an evaluate config's learned rows: `ckpts`' values,
    or `ckpt_path` for `agent=learned`."""
    ckpts = cfg.get("ckpts") or {}
    paths = list(ckpts.values()) if isinstance(ckpts, Mapping) and ckpts else []
    if not paths and cfg.get("agent", "learned") == "learned" and cfg.get("ckpt_path"):
        paths = [cfg.ckpt_path]
    return paths


def follow_checkpoint_data(cfg, overrides) -> str | None:
    """Evaluate on the dataset the checkpoints were trained on, unless the command line names one.

    Replaces `cfg.data` (in place) by the data spec of the learned agents' train run
    (`<run>/config.yaml`); returns that spec's name, or None when `cfg.data` stays as composed (no
    learned agent, a checkpoint outside a run directory, or `data=` / `data.*` given). Agents of
    different datasets need `data=` to say which episodes to use."""
    from omegaconf import open_dict

    if explicit_data(overrides):
        return None
    paths = learned_checkpoints(cfg)
    specs = {}
    for path in paths:
        saved = run_config_file(path)
        data = OmegaConf.load(saved).get("data") if saved else None
        if data is not None:
            specs[str(path)] = OmegaConf.to_container(data, resolve=True)
    if not specs:
        return None
    distinct = {OmegaConf.to_yaml(OmegaConf.create(d)) for d in specs.values()}
    if len(distinct) > 1:
        names = ", ".join(f"{p}: data={d.get('name')}" for p, d in specs.items())
        raise IgnavError(
            f"the checkpoints were trained on different datasets ({names}); choose the episodes "
            "with data=<name> (or episodes=<file.json.gz>)"
        )
    data = next(iter(specs.values()))
    with open_dict(cfg):
        cfg.data = OmegaConf.create(data)
    return str(data.get("name"))


# The eval settings of a camera-only test recipe, which travel with its train run (follow_checkpoint_eval).
FOLLOWED_EVAL = ("goal_source", "stop", "tracking")


def follow_checkpoint_eval(cfg, overrides) -> list[str]:
    """Evaluate a run trained for a camera-only test as its training configured it.

    Where the learned agents' train run (`<run>/config.yaml`) set `eval.goal_source=tracker` or
    `eval.stop=tracking` (the quickstart does), its `eval.goal_source`, `eval.stop` and
    `eval.tracking` replace the composed ones (in place), each unless the command line sets it
    (`eval.stop=...`, `eval.tracking.radius=...`); a setting of `eval.tracking` the run does not
    record keeps its composed value. Agents whose runs differ there are left as composed. Returns
    the settings followed, as `key=value` strings."""
    from omegaconf import open_dict

    paths = learned_checkpoints(cfg)
    saved = []
    for path in paths:
        file = run_config_file(path)
        ev = OmegaConf.load(file).get("eval") if file else None
        ev = OmegaConf.to_container(ev, resolve=True) if ev is not None else {}
        saved.append({k: ev.get(k) for k in FOLLOWED_EVAL})
    if not saved or any(s != saved[0] for s in saved):
        return []
    run = saved[0]
    if run.get("goal_source") != "tracker" and run.get("stop") != "tracking":
        return []
    keys = [str(o).lstrip("+~").split("=")[0] for o in overrides]
    composed = OmegaConf.to_container(cfg.eval, resolve=True)
    followed = []
    with open_dict(cfg):
        for key in FOLLOWED_EVAL:
            given = any(k == f"eval.{key}" or k.startswith(f"eval.{key}.") for k in keys)
            saved_value = run.get(key)
            if isinstance(saved_value, dict) and isinstance(composed.get(key), dict):
                # settings added since the run was trained keep their defaults
                saved_value = {**composed[key], **saved_value}
            if given or saved_value is None or saved_value == composed.get(key):
                continue
            cfg.eval[key] = saved_value
            value = saved_value if not isinstance(saved_value, dict) else "{...}"
            followed.append(f"eval.{key}={value}")
    return followed


def warn_sim_mismatch(ckpt: Path, sim_cfg, label: str) -> list[str]:
    """Warn when the camera settings differ from those the run was trained with (its config.yaml)."""
    saved = ckpt.parent.parent / "config.yaml"
    if not saved.is_file():
        return []
    run_sim = OmegaConf.load(saved).get("sim") or {}
    keys = ("width", "height", "hfov_deg", "camera_height")
    diffs = [
        f"sim.{k}={sim_cfg.get(k)} (trained with {run_sim.get(k)})"
        for k in keys
        if k in run_sim and k in sim_cfg and run_sim.get(k) != sim_cfg.get(k)
    ]
    if diffs:
        # A deliberate robustness test is allowed, so this warns instead of failing.
        log.warning("%s: observations differ from training: %s", label, ", ".join(diffs))
    return diffs
