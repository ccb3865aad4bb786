"""What every Hydra app shares about its run directory and its command line.

Importing this module registers the resolvers behind conf/hydra/default.yaml (`ignav_run_dir`,
`ignav_output_subdir`: a resumed run writes into its own run directory; and, by importing
`ignav.utils.launch`, `ignav_slurm_gpus`) and, by importing `ignav.schema`, the structured config
groups (Hydra's ConfigStore). `hydra_app` is the one decorator every Hydra app's `main` uses: it
refuses an unknown option of a config group (`data=smok`) and an unknown key of a structured group
(`eval.stpo=sample`, naming `eval.stop`) in one line before Hydra composes anything. `RunDirGuard`
(a Hydra callback named in conf/hydra/default.yaml) notes, before Hydra makes the run directory,
what of it already exists, so that `discard_refused_run_dir` can take back exactly what a refused
command added: the folders it created, a resume's `.hydra/resume-<stamp>/` and the lines it
appended to a log. `compose_app_config` composes an app's config for a script that does not run it.
"""

from __future__ import annotations

import functools
import inspect
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

import ignav.utils.launch  # noqa: F401  (registers the SLURM launcher's resolver)
from ignav.errors import IgnavError, exit_on_error
from ignav.schema import command_line_problem  # (+ the structured groups in Hydra's ConfigStore)

_FRESH: dict[str, str] = {}  # a fresh run's stamped directory -> the one this process takes


def fresh_run_dir(default: str) -> str:
    """`default` (a time-stamped run directory), or `<default>-2`, `-3`, ... where a run started
    in the same second already took it; the same answer every time in one process."""
    if default not in _FRESH:
        chosen, k = default, 1
        while Path(chosen).exists():
            k += 1
            chosen = f"{default}-{k}"
        _FRESH[default] = chosen
    return _FRESH[default]


def run_dir_of(ckpt_path, default: str) -> str:
    """hydra.run.dir: the run directory of `<run>` or `<run>/checkpoints/x.ckpt`, else `default`
    (`fresh_run_dir`: two runs started in the same second get two directories)."""
    if ckpt_path not in (None, "", "null"):
        path = Path(str(ckpt_path)).expanduser().resolve()
        run = (
            path if path.is_dir() else path.parent.parent
        )  # a run dir, or <run>/checkpoints/x.ckpt
        if (run / "config.yaml").is_file():
            return str(run)
    return fresh_run_dir(default) if default else default


def output_subdir_of(ckpt_path, stamp: str) -> str:
    """hydra.output_subdir: a resume keeps the run's original .hydra/ files and adds its own."""
    fresh = run_dir_of(ckpt_path, "") == ""
    return ".hydra" if fresh else f".hydra/resume-{stamp}"


OmegaConf.register_new_resolver("ignav_run_dir", run_dir_of, replace=True)
OmegaConf.register_new_resolver("ignav_output_subdir", output_subdir_of, replace=True)


# ---------------------------------------------------------------------------- config-group options
def _options(group_dir: Path) -> list[str]:
    """The options of a config group: its yaml files, as Hydra names them (sub/dir/name)."""
    return sorted(str(p.relative_to(group_dir).with_suffix("")) for p in group_dir.rglob("*.yaml"))


def unknown_option(conf_dir: Path, args: list[str]) -> str | None:
    """The problem with the first `group=option` of `args` whose option `conf_dir/group/` lacks, as
    one line naming the group's options; None when every group option exists. Hydra's own groups
    (`hydra/...`), sweeps over functions, interpolations and deletions are left to Hydra, and so
    is every option when the command adds a config folder (`--config-dir`, `hydra.searchpath`)."""
    more = ("--config-dir", "-cd", "--config-path", "-cp", "hydra.searchpath", "+hydra.searchpath")
    if any(arg.startswith(more) for arg in args):
        return None
    for arg in args:
        if arg.startswith("-") or "=" not in arg:
            continue
        key, _, value = arg.partition("=")
        group = key.lstrip("+~").partition("@")[0]
        if not group or "." in group or group.startswith("hydra") or value in ("", "null"):
            continue
        group_dir = conf_dir / group
        if not group_dir.is_dir() or any(c in value for c in "()${}'\" "):
            continue
        names = value[1:-1] if value.startswith("[") and value.endswith("]") else value
        for name in (n.strip() for n in names.split(",")):
            if name and not (group_dir / f"{name}.yaml").is_file():
                return (
                    f"{arg} is not valid (config group {group}): no {group}/{name}.yaml; "
                    f"expected one of {' | '.join(_options(group_dir))}"
                )
    return None


def hydra_app(config_path: str, config_name: str) -> Callable:
    """`hydra.main(version_base="1.3", config_path=..., config_name=...)` that first refuses an
    unknown config-group option or structured-group key on the command line with one `error:` line
    (exit 2)."""
    import hydra

    def decorate(task: Callable) -> Callable:
        hydra_main = hydra.main(
            version_base="1.3", config_path=config_path, config_name=config_name
        )(task)
        conf_dir = Path(inspect.getfile(task)).resolve().parent / config_path

        @functools.wraps(hydra_main)
        def main():
            with exit_on_error():
                why = unknown_option(conf_dir, sys.argv[1:]) or command_line_problem(sys.argv[1:])
                if why:
                    raise IgnavError(why)
            return hydra_main()

        return main

    return decorate


def compose_app_config(config_name: str, overrides=()) -> DictConfig:
    """An app's config (conf/<config_name>.yaml) composed with `overrides`, as the app would
    compose it, for a script that uses it without running the app (the structured groups are
    registered by this module). IgnavError (one line) on a bad override."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    from ignav import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        try:
            return compose(config_name, overrides=list(overrides))
        except HydraException as err:  # a bad override: one line, as the apps say it
            raise IgnavError(str(err).splitlines()[0]) from None


# ---------------------------------------------------------------------------- refused commands
_BEFORE: dict[str, dict] = {}  # run directory -> what of it existed before Hydra made it

try:
    from hydra.experimental.callback import Callback as _Callback
except ImportError:  # pragma: no cover (hydra-core < 1.1)
    _Callback = object


class RunDirGuard(_Callback):
    """Hydra callback (conf/hydra/default.yaml): before a run's job starts, note which of its run
    directory's folders, its output subdir and its top-level logs already exist."""

    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        run = Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()
        subdir = OmegaConf.select(config, "hydra.output_subdir")
        created = []  # the folders this run will create, the run directory first ([]: it exists)
        for folder in (run, *run.parents):
            if folder.exists():
                break
            created.append(folder)
        _BEFORE[str(run)] = {
            "created": created,
            "subdir": None if subdir is None else run / str(subdir),
            "subdir_existed": subdir is not None and (run / str(subdir)).exists(),
            "logs": {p.name: p.stat().st_size for p in run.glob("*.log")},
        }

    def on_run_end(self, config: DictConfig, **kwargs) -> None:
        _BEFORE.pop(str(Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()), None)


HYDRA_START_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}  # what Hydra writes in .hydra/


def discard_refused_run_dir() -> None:
    """Take back what this Hydra job added to disk before its command was refused: the run
    directory it created (unless it holds weights: refused once training began, e.g. on a nan loss)
    and the folders above it that it created, while empty; in a run directory that existed (a
    resume's), the output subdir it added (`.hydra/resume-<stamp>/`), the logs it began and the lines
    it appended to the others. A job whose start was not noted (a multirun's) removes its run
    directory only when it holds nothing but what Hydra wrote as the job started. Outside a Hydra
    job, nothing happens."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return
    run = Path(HydraConfig.get().runtime.output_dir)
    before = _BEFORE.pop(str(run.absolute()), None)
    if before is None:
        _discard_start_files(run, f"{HydraConfig.get().job.name}.log")
        return
    _close_logs_under(run)
    if before["created"]:
        if _holds_weights(run):
            return  # refused after training began (e.g. a nan loss): its checkpoints stay
        # The run directory this job made goes; a folder above it only while empty (another job
        # may have begun to fill it meanwhile).
        shutil.rmtree(before["created"][0], ignore_errors=True)
        for folder in before["created"][1:]:
            try:
                folder.rmdir()
            except OSError:
                break
        return
    if before["subdir"] is not None and not before["subdir_existed"]:
        shutil.rmtree(before["subdir"], ignore_errors=True)
    for log in run.glob("*.log"):
        size = before["logs"].get(log.name)
        if size is None:
            log.unlink(missing_ok=True)
        elif log.stat().st_size > size:
            with open(log, "r+b") as f:
                f.truncate(size)


WEIGHT_SUFFIXES = (".ckpt", ".pt", ".safetensors")  # what a refusal never takes back


def _holds_weights(run: Path) -> bool:
    """Whether `run` holds a checkpoint or weights file (what a job wrote once training began)."""
    return any(p.suffix in WEIGHT_SUFFIXES and p.is_file() for p in run.rglob("*"))


def _close_logs_under(run: Path) -> None:
    """Close and detach the logging file handlers writing under `run` (the job's own log), so
    nothing writes there after its files are taken back."""
    import logging

    root = logging.getLogger()
    for handler in root.handlers[:]:
        name = getattr(handler, "baseFilename", None)
        if name and Path(name).is_relative_to(run.absolute()):
            handler.close()
            root.removeHandler(handler)


def _discard_start_files(run: Path, log: str) -> None:
    """Remove `run` when it holds only `.hydra/` with Hydra's three start files and `log`."""
    hydra_dir = run / ".hydra"
    entries = {p.name for p in run.iterdir()} if run.is_dir() else set()
    if not entries <= {".hydra", log} or not hydra_dir.is_dir():
        return
    if not {p.name for p in hydra_dir.iterdir()} <= HYDRA_START_FILES:
        return
    shutil.rmtree(run)
