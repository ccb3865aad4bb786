"""Reading results: every file the report (and its W&B panels) reads is read here, nowhere else.

Runs are found by file markers, never by a directory layout, so any `hydra.run.dir` /
`hydra.sweep.dir` works:

- a **train run** is a directory with a run config (`config.yaml` holding `task_name`, or
  `.hydra/config.yaml`) and task `train`, or with `test_accuracy.csv`; it is complete once the
  offline test wrote `test_accuracy.csv` (per-window accuracy: `test_window_accuracy.csv`);
- an **evaluate run** is a directory with `summary.json` (agents -> per-category rows), or a run
  config of task `evaluate`; complete once `summary.json` exists. Videos are `videos/*.gif|mp4`,
  final-path maps `paths/*.png`;
- a **sweep** is a Hydra multirun: a directory with `multirun.yaml`, or runs whose
  `.hydra/hydra.yaml` says `mode: MULTIRUN` (their `hydra.sweep.dir` groups them);
- a **study file** is a CSV recognised by its header (the layouts the apps write: `results.csv`,
  `sweep.csv`, `test_accuracy.csv`, `test_window_accuracy.csv`), as in `experiments/`.

Config keys are compared under canonical names: `KEY_ALIASES` maps old spellings to new ones
(`sampling.k` -> `eval.sampling.k`, ...), override keys lose their `+`/`++`/`~` prefix, and swept
axes are matched by key suffix (`SWEEP_AXES`), so renamed or re-nested keys keep working. What
cannot be read becomes one `skipped:` line (`Discovery.skipped`), never an exception, unless
nothing at all is left (`IgnavError`).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ignav.errors import IgnavError
from ignav.eval.eval_sweep import EVAL_SWEEP_DIR

# Directories never holding runs of their own (pruned from the walk).
PRUNE = {"wandb", "checkpoints", "videos", "paths", ".hydra", "csv", "tensorboard", "__pycache__"}
MAX_DEPTH = 8
VIDEO_EXT = (".gif", ".mp4", ".webm")

# Old spelling -> canonical spelling (the first present in a config wins; the others are dropped).
KEY_ALIASES = {
    "sampling.k": "eval.sampling.k",
    "sampling.temperature": "eval.sampling.temperature",
    "model.context_length": "datamodule.context_length",
    "data.context_length": "datamodule.context_length",
    "bootstrap.num_resamples": "eval.online.bootstrap_resamples",
}
# (label, key suffixes): the axes a sweep plot may have, matched on canonical keys by suffix.
SWEEP_AXES = (
    ("k (top-k)", ("sampling.k",)),
    ("T (context length)", ("context_length",)),
    ("decoder layers", ("policy.n_layers",)),
    ("decoder width", ("policy.d_model",)),
    ("DAgger round", ("dagger.round", "dagger_round", "dagger.rounds")),
    ("stop threshold", ("stop_threshold",)),
    ("temperature", ("sampling.temperature",)),
    ("learning rate", ("optimizer.lr",)),
    ("epochs", ("trainer.max_epochs",)),
    ("seed", ("seed",)),
)
# Keys that differ between any two runs but say nothing about them.
NOISE_PREFIXES = ("paths.", "hydra.", "logger.", "callbacks.", "run.", "sweep.", "job.")
NOISE_KEYS = {"ckpt_path", "output_subdir", "progress", "num_threads", "torch_threads", "label",
              "task_name", "device", "batch_size", "agent", "baselines", "ckpts"}  # fmt: skip
NOISE_PREFIXES_EVAL = ("video.",)
# A learned agent's training-config keys shown in its evaluate rows: prefix -> row key prefix.
# Model, encoder and context length keep their names (they describe the agent, and a train run's
# row uses the same names); the training seed and experiment are `train.*` (evaluate has its own).
TRAIN_KEYS_FOR_EVAL = {
    "model.": "",
    "encoder.name": "",
    "encoder.pretrained": "",
    "datamodule.context_length": "",
    "trainer.max_epochs": "",
    "seed": "train.",
    "experiment_name": "train.",
}

RESULTS_HEAD = {"agent", "path_type", "difficulty", "n", "success", "spl"}
SWEEP_HEAD = {"job", "agent", "n", "success", "spl"}
ACCURACY_HEAD = {"path_type", "difficulty", "accuracy", "steps"}
WINDOW_HEAD = {"path_type", "difficulty", "window_index", "mean", "std", "trajectories"}


@dataclass
class Run:
    """One complete result: a train run, an evaluate run, or a study file (pseudo-run)."""

    path: Path
    kind: str  # train | evaluate | study
    name: str = ""
    group: str | None = None  # sweep (multirun dir, or study sweep file) it belongs to
    config: dict[str, Any] = field(default_factory=dict)  # flat, canonical keys
    overrides: dict[str, str] = field(default_factory=dict)  # canonical key -> value
    dataset: str | None = None
    offline: list[dict] | None = (
        None  # test_accuracy.csv rows (path_type, difficulty, accuracy, steps)
    )
    windows: list[dict] | None = None  # test_window_accuracy.csv rows
    online: dict[str, list[dict]] | None = None  # agent -> per-category rows + overall
    agent_config: dict[str, dict[str, Any]] = field(default_factory=dict)  # agent -> train.* keys
    videos: list[Path] = field(default_factory=list)
    path_maps: list[Path] = field(default_factory=list)
    confusion_md: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # summary.json's other fields

    def encoder(self, agent: str | None = None) -> str:
        """`<encoder> (pretrained|random weights)` of the run (of the agent's training run)."""
        cfg = row_config(self, agent)
        name = cfg.get("encoder.name")
        if name is None:
            return "–"
        pre = cfg.get("encoder.pretrained")
        return f"{name} ({'pretrained' if pre else 'random weights'})" if pre is not None else name


@dataclass
class Discovery:
    """What the inputs held: complete runs, and one line per thing skipped."""

    runs: list[Run]
    skipped: list[str]
    dataset: str | None = None


# ------------------------------------------------------------------------------------------------
# Small readers
# ------------------------------------------------------------------------------------------------


def _num(value: str):
    """A CSV cell as int/float when it is one, else the string."""
    try:
        return int(value)
    except (TypeError, ValueError):
        pass
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


def read_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a CSV file with numeric cells converted."""
    with open(path, newline="") as f:
        return [{k: _num(v) for k, v in row.items()} for row in csv.DictReader(f)]


def csv_header(path: Path) -> set[str]:
    """The column names of a CSV file (empty when unreadable)."""
    try:
        with open(path, newline="") as f:
            return set(next(csv.reader(f), []))
    except (OSError, UnicodeDecodeError, csv.Error):
        return set()


def canonical_key(key: str) -> str:
    """An override or config key under its canonical spelling (no +/~ prefix, new names)."""
    key = key.lstrip("+~")
    return KEY_ALIASES.get(key, key)


def parse_overrides(items) -> dict[str, str]:
    """`key=value` overrides -> {canonical key: value} (group overrides like `data=smoke` too)."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = str(item).partition("=")
        if sep and not key.startswith("hydra"):
            out[canonical_key(key)] = value
    return out


def _flatten(node, prefix: str = "") -> dict[str, Any]:
    from omegaconf import DictConfig, ListConfig, OmegaConf

    out: dict[str, Any] = {}
    if isinstance(node, DictConfig):
        for key in node:
            try:
                value = node[key]
            except Exception:  # an interpolation that cannot be resolved here (${hydra:...})
                value = OmegaConf.to_container(node, resolve=False).get(key)
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    if isinstance(node, ListConfig):
        try:
            node = OmegaConf.to_container(node, resolve=True)
        except Exception:
            node = OmegaConf.to_container(node, resolve=False)
    out[prefix[:-1]] = node
    return out


def canonical_config(flat: dict[str, Any]) -> dict[str, Any]:
    """Flat config under canonical keys.

    Where a config has both spellings, the old one is an alias of the new (`sampling.k:
    ${eval.sampling.k}`), so they differ only when the user overrode the alias, which the app then
    used: the old spelling's value wins.
    """
    out = {k: v for k, v in flat.items() if k not in KEY_ALIASES}
    for old, new in KEY_ALIASES.items():
        if old in flat:
            out[new] = flat[old]
    return out


def load_config(run_dir) -> tuple[Any, Path] | None:
    """(the run's config as an OmegaConf DictConfig, its file): `config.yaml` (resolved) or else
    `.hydra/config.yaml`, the first that is an ignav app's config (has `task_name`); None if neither."""
    from omegaconf import OmegaConf

    run_dir = Path(run_dir)
    for path in (run_dir / "config.yaml", run_dir / ".hydra" / "config.yaml"):
        if path.is_file():
            try:
                cfg = OmegaConf.load(path)
            except Exception:
                continue
            if OmegaConf.is_dict(cfg) and "task_name" in cfg:
                return cfg, path
    return None


def read_config(run_dir: Path) -> dict[str, Any]:
    """The run's config, flat, canonical keys: `config.yaml` (resolved) or `.hydra/config.yaml`."""
    from omegaconf import OmegaConf

    found = load_config(run_dir)
    if found is None:
        return {}
    cfg, path = found
    flat = _flatten(cfg)
    if path.parent.name == ".hydra":
        # Unresolved: what depends on the run's environment or its paths
        # (IGNAV_ROOT, data.dir) would resolve in the report's, not the run's.
        raw = _flatten_raw(OmegaConf.to_container(cfg, resolve=False))
        flat = {k: v for k, v in flat.items() if not _depends_on_env(raw.get(k))}
    return canonical_config(flat)


ENV_DEPENDENT = ("oc.env", "paths.", "hydra:")


def _depends_on_env(raw) -> bool:
    return isinstance(raw, str) and "${" in raw and any(m in raw for m in ENV_DEPENDENT)


def _flatten_raw(node, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flatten_raw(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def _absolute_paths(config: dict[str, Any], cwd) -> None:
    """Relative `data.dir` / `paths.*` of a run, made absolute against the run's own working
    directory (as the app resolved them), not the report's."""
    if not cwd:
        return
    for key, value in config.items():
        path_key = key == "data.dir" or key.startswith("paths.")
        relative = isinstance(value, str) and value and not Path(value).is_absolute()
        if path_key and relative and "${" not in value:
            config[key] = os.path.normpath(Path(cwd) / value)


def read_hydra(run_dir: Path) -> dict[str, Any]:
    """mode, sweep dir, job number and task overrides from `.hydra/hydra.yaml` (empty if none)."""
    from omegaconf import OmegaConf

    path = run_dir / ".hydra" / "hydra.yaml"
    if not path.is_file():
        return {}
    try:
        h = OmegaConf.to_container(OmegaConf.load(path), resolve=False).get("hydra", {})
    except Exception:
        return {}
    sweep_dir = (h.get("sweep") or {}).get("dir")
    if isinstance(sweep_dir, str) and "${" in sweep_dir:
        # Hydra keeps the configured pattern (`${paths.log_dir}/.../${now:...}`), not the directory
        # it made: the sweep directory is the job's nearest ancestor holding multirun.yaml.
        sweep_dir = _multirun_dir(run_dir)
    return {
        "mode": str(h.get("mode") or ""),
        "sweep_dir": sweep_dir,
        "job_num": (h.get("job") or {}).get("num"),
        "overrides": (h.get("overrides") or {}).get("task") or [],
        "cwd": (h.get("runtime") or {}).get("cwd"),
    }


def _multirun_dir(job_dir: Path) -> str:
    """The directory of the multirun a job belongs to (its parent when no multirun.yaml is found)."""
    for parent in list(job_dir.resolve().parents)[:3]:
        if (parent / "multirun.yaml").is_file():
            return str(parent)
    return str(job_dir.resolve().parent)


def read_overrides(run_dir: Path) -> list[str]:
    """The command line's overrides (`.hydra/overrides.yaml`)."""
    from omegaconf import OmegaConf

    path = run_dir / ".hydra" / "overrides.yaml"
    if path.is_file():
        try:
            return [str(x) for x in OmegaConf.to_container(OmegaConf.load(path))]
        except Exception:
            return []
    return []


def _media(folder: Path, exts) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in exts and p.name[0] != ".")


# ------------------------------------------------------------------------------------------------
# Runs
# ------------------------------------------------------------------------------------------------


def is_run_dir(d: Path) -> bool:
    """Whether `d` carries a run marker (a config with task_name, summary.json, test tables)."""
    if (d / "summary.json").is_file() or (d / "test_accuracy.csv").is_file():
        return True
    return (d / ".hydra" / "config.yaml").is_file() or _has_task_config(d / "config.yaml")


def _has_task_config(path: Path) -> bool:
    if not path.is_file():
        return False
    try:
        return any(line.startswith("task_name:") for line in path.read_text().splitlines())
    except (OSError, UnicodeDecodeError):
        return False


def read_run(run_dir) -> Run:
    """Read one run directory; IgnavError (the reason) when it is not complete."""
    d = Path(run_dir)
    config = read_config(d)
    hydra = read_hydra(d)
    _absolute_paths(config, hydra.get("cwd"))
    task = str(config.get("task_name") or "")
    summary_path = d / "summary.json"
    if task == "evaluate" or (not task and summary_path.is_file()):
        kind = "evaluate"
    elif task == "train" or (d / "test_accuracy.csv").is_file():
        kind = "train"
    else:
        raise IgnavError(f"task {task!r} is not one the report reads (train, evaluate)")
    overrides = read_overrides(d) or list(hydra.get("overrides") or [])
    run = Run(path=d, kind=kind, config=config)
    if kind == "train":
        acc = d / "test_accuracy.csv"
        if not acc.is_file():
            if config.get("test") is False:
                raise IgnavError("trained without the offline test (test=false): no test results")
            raise IgnavError(
                "interrupted or still running: no test results yet (test_accuracy.csv)"
            )
        run.offline = read_csv(acc)
        win = d / "test_window_accuracy.csv"
        run.windows = read_csv(win) if win.is_file() else None
        conf = d / "test_confusion.md"
        run.confusion_md = conf.read_text() if conf.is_file() else None
    else:
        if not summary_path.is_file():
            raise IgnavError("interrupted or still running: no results yet (summary.json)")
        try:
            summary = json.loads(summary_path.read_text())
            agents = summary["agents"]
            assert isinstance(agents, dict) and agents
        except Exception:
            raise IgnavError("summary.json is not an ignav.evaluate summary") from None
        run.online = agents
        sampling = summary.get("sampling") or {}  # what the rollouts used
        for key in ("k", "temperature"):
            if key in sampling:
                config[f"eval.sampling.{key}"] = sampling[key]
        run.extra = {k: v for k, v in summary.items() if k != "agents"}
        overrides = overrides or list(summary.get("overrides") or [])
        for spec in summary.get("agents_spec") or []:
            ckpt = spec.get("checkpoint")
            if ckpt:
                train_cfg = _train_config_of(Path(ckpt), d)
                if train_cfg:
                    run.agent_config[spec["label"]] = train_cfg
        run.videos = _media(d / "videos", VIDEO_EXT)
        run.path_maps = _media(d / "paths", (".png",))
        if "data.name" not in config and summary.get("episodes_file"):
            config["data.name"] = Path(summary["episodes_file"]).parent.name
    run.overrides = parse_overrides(overrides)
    run.dataset = str(config["data.name"]) if config.get("data.name") is not None else None
    if hydra.get("mode", "").endswith("MULTIRUN") and hydra.get("sweep_dir"):
        run.group = str(hydra["sweep_dir"])
    return run


def _train_config_of(ckpt: Path, eval_dir: Path) -> dict[str, Any]:
    """TRAIN_KEYS_FOR_EVAL of the run that wrote `ckpt` (a relative path: from cwd or eval dir)."""
    for base in (Path.cwd(), eval_dir, eval_dir.parent):
        p = ckpt if ckpt.is_absolute() else base / ckpt
        run_dir = p.parent.parent
        if (run_dir / "config.yaml").is_file() or (run_dir / ".hydra").is_dir():
            cfg = read_config(run_dir)
            out = {}
            for k, v in cfg.items():
                for t, prefix in TRAIN_KEYS_FOR_EVAL.items():
                    if k == t or (t.endswith(".") and k.startswith(t)):
                        out[prefix + k] = v
            return out
    return {}


# ------------------------------------------------------------------------------------------------
# Study files (experiments/): CSVs in the layouts the apps write
# ------------------------------------------------------------------------------------------------


def read_study_csv(path: Path, group_root: Path) -> list[Run]:
    """Pseudo-runs from one CSV in a known layout; [] for any other CSV."""
    head = csv_header(path)
    rows = read_csv(path) if head else []
    stem = (
        str(path.relative_to(group_root).with_suffix(""))
        if group_root in path.parents
        else path.stem
    )
    if not rows:
        return []
    if head >= SWEEP_HEAD:
        runs: dict[str, Run] = {}
        for r in rows:
            job = str(r.pop("job"))
            run = runs.get(job)
            if run is None:
                over = parse_overrides(job.split())
                run = runs[job] = Run(path=path, kind="study", name=f"{stem} [{job}]", group=stem)
                run.overrides, run.config = over, dict(over)
                run.online = {}
            agent = str(r.pop("agent"))
            run.online[agent] = [{"path_type": "overall", "difficulty": "overall", **r}]
        return list(runs.values())
    if head >= RESULTS_HEAD:
        online: dict[str, list[dict]] = {}
        for r in rows:
            online.setdefault(str(r.pop("agent")), []).append(r)
        return [Run(path=path, kind="study", name=stem, online=online)]
    if head >= WINDOW_HEAD:
        return [Run(path=path, kind="study", name=stem, windows=rows)]
    if head >= ACCURACY_HEAD:
        return [Run(path=path, kind="study", name=stem, offline=rows)]
    return []


# ------------------------------------------------------------------------------------------------
# Discovery
# ------------------------------------------------------------------------------------------------


def discover(inputs, dataset: str | None = None) -> Discovery:
    """Every complete run under the inputs, one dataset, and a line per input or run skipped."""
    runs: list[Run] = []
    skipped: list[str] = []
    for item in inputs:
        root = Path(item)
        if not root.exists():
            skipped.append(f"{root}: no such file or directory")
            continue
        found, lines = _scan(root)
        skipped += lines
        if not found:
            if not lines:
                skipped.append(
                    f"{root}: no runs found (looked for summary.json, test_accuracy.csv, "
                    ".hydra/config.yaml, multirun.yaml and result CSVs)"
                )
            continue
        runs += found
    # The same directory given twice (or nested inputs): keep the first.
    seen: set[tuple[str, str]] = set()
    unique = []
    for r in runs:
        key = (str(r.path.resolve()), r.name if r.kind == "study" else "")
        if key not in seen:
            seen.add(key)
            unique.append(r)
    runs = unique
    chosen = _choose_dataset(runs, dataset)
    kept = []
    for r in runs:
        if chosen is not None and r.dataset is not None and r.dataset != chosen:
            skipped.append(
                f"{r.path}: dataset {r.dataset!r} differs from {chosen!r} (one report compares "
                f"runs of one dataset; pick another with --dataset {r.dataset})"
            )
        else:
            kept.append(r)
    if dataset is not None and not any(r.dataset == dataset for r in kept):
        known = sorted({r.dataset for r in runs if r.dataset})
        raise IgnavError(f"--dataset {dataset}: no run of that dataset (found: {known or 'none'})")
    if not kept:
        detail = "; ".join(skipped) if skipped else "nothing given"
        raise IgnavError(f"no complete runs to report ({detail})")
    _name_runs(kept)
    return Discovery(runs=kept, skipped=skipped, dataset=chosen)


def _choose_dataset(runs: list[Run], wanted: str | None) -> str | None:
    if wanted is not None:
        return wanted
    counts = Counter(r.dataset for r in runs if r.dataset is not None)
    if not counts:
        return None
    top = max(counts.values())
    return next(r.dataset for r in runs if r.dataset is not None and counts[r.dataset] == top)


def _scan(root: Path) -> tuple[list[Run], list[str]]:
    runs: list[Run] = []
    skipped: list[str] = []
    if root.is_file():
        if root.suffix == ".csv":
            found = read_study_csv(root, root.parent)
            return found, ([] if found else [f"{root}: not a CSV layout the report reads"])
        return [], [f"{root}: not a run directory or a result CSV"]
    for dirpath, dirnames, filenames in os.walk(root):
        d = Path(dirpath)
        depth = len(d.relative_to(root).parts)
        dirnames[:] = sorted(
            n
            for n in dirnames
            if n not in PRUNE and not n.startswith(".") and not n.endswith(".zarr")
            and depth < MAX_DEPTH
        )  # fmt: skip
        if is_run_dir(d):
            # A run holds no other runs, except a train run's evaluations of an eval.* sweep.
            dirnames[:] = [EVAL_SWEEP_DIR] if (d / EVAL_SWEEP_DIR).is_dir() else []
            try:
                run = read_run(d)
            except IgnavError as err:
                skipped.append(f"{d}: {err}")
                continue
            in_sweep = (d.parent / "multirun.yaml").is_file() or d.parent.name == EVAL_SWEEP_DIR
            if run.group is None and in_sweep:
                run.group = str(d.parent)
            runs.append(run)
            continue
        if d.name == EVAL_SWEEP_DIR:
            continue  # its sweep.csv/md repeat the jobs' own results, read from the jobs
        if "multirun.yaml" in filenames:
            continue  # its sweep.csv/md repeat the jobs' own results, read from the jobs
        for name in sorted(filenames):
            if name.endswith(".csv") and not name.startswith("."):
                runs += read_study_csv(d / name, root)
    return runs, skipped


def _name_runs(runs: list[Run]) -> None:
    """Short display names: run paths relative to their common parent."""
    dirs = [r.path.resolve() for r in runs if r.kind != "study"]
    common = Path(os.path.commonpath(dirs)) if dirs else None
    if common is not None and (len(dirs) == 1 or common in dirs):
        common = (
            common.parent
        )  # a run among the others (a train run and its eval sweep) keeps its name
    for r in runs:
        if r.kind == "study":
            continue
        rel = r.path.resolve().relative_to(common) if common else r.path
        r.name = str(rel) or r.path.name


# ------------------------------------------------------------------------------------------------
# Comparing runs
# ------------------------------------------------------------------------------------------------


def row_config(run: Run, agent: str | None = None) -> dict[str, Any]:
    """The config a table row compares: the run's, overlaid with its agent's training keys."""
    return {**run.config, **run.agent_config.get(agent or "", {})}


def differing_keys(configs: list[dict[str, Any]]) -> list[str]:
    """Keys with two or more values among the configs that have them (noise left out), stable order.

    A key only some configs have (an evaluate-only setting beside train runs) counts only when
    those that have it disagree.
    """
    if len(configs) < 2:
        return []
    keys: list[str] = []
    seen: set[str] = set()
    for c in configs:
        for k in c:
            if k not in seen:
                seen.add(k)
                keys.append(k)
    out = []
    for k in keys:
        if k in NOISE_KEYS or k.startswith(NOISE_PREFIXES + NOISE_PREFIXES_EVAL):
            continue
        values = {json.dumps(c[k], sort_keys=True, default=str) for c in configs if k in c}
        if len(values) > 1:
            out.append(k)
    return out


def axis_label(key: str) -> str | None:
    """The sweep axis a canonical key is (`k (top-k)`, `T (context length)`, ...), else None."""
    for label, suffixes in SWEEP_AXES:
        if any(key == s or key.endswith("." + s) for s in suffixes):
            return label
    return None


def swept_keys(runs: list[Run]) -> list[str]:
    """The keys a group of runs sweeps: differing overrides first, else differing sweep-axis keys."""
    if len(runs) < 2:
        return []
    over = differing_keys([r.overrides for r in runs])
    over = [k for k in over if "." in k or axis_label(k)]  # group choices (data=...) are no axis
    if over:
        return over
    return [k for k in differing_keys([r.config for r in runs]) if axis_label(k)]


def value_of(run: Run, key: str, agent: str | None = None):
    """A key's value for a row: the run's override, the agent's training config, the run's config."""
    for source in (run.overrides, run.agent_config.get(agent or "", {}), run.config):
        if key in source:
            return _num(source[key]) if isinstance(source[key], str) else source[key]
    return None


def media_by_agent(run: Run, files: list[Path]) -> dict[str, list[Path]]:
    """Video / path-map files per agent label (files are named `<label>_<episode id>`)."""
    labels = sorted(
        run.online or {}, key=len, reverse=True
    )  # longest first: `ours-2` before `ours`
    out: dict[str, list[Path]] = {a: [] for a in run.online or {}}
    for p in files:
        label = next((a for a in labels if p.stem.startswith(_safe_label(a) + "_")), "other")
        out.setdefault(label, []).append(p)
    return {a: fs for a, fs in out.items() if fs}


def _safe_label(label: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label)  # as ignav.eval.online names the files


def overall(rows: list[dict]) -> dict | None:
    """The `overall` row of an agent's per-category rows."""
    return next((r for r in rows if r.get("path_type") == "overall"), None)


def offline_overall(run: Run) -> float | None:
    """Overall offline accuracy (the `all/all` row)."""
    for r in run.offline or []:
        if r.get("path_type") == "all" and r.get("difficulty") == "all":
            return float(r["accuracy"])
    return None


def is_nan(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))
