"""The report's tables and plots in a W&B run, run grouping, and a reader of offline W&B run files.

- `log_run_panels(wandb_run, run_dir)`: reads the run directory with `ignav.report.runs` (as the
  HTML report does) and logs, under `report/`: a train run's Table 3 layout, its accuracy rows, the
  per-window table and the window plot; an evaluate run's Table 2 layout, the per-category rows
  with 95% CIs and n, the failure taxonomy (table + stacked bars). Rollout videos and path maps are
  logged by `ignav.eval.online` as `online/video/*` and `online/path/*`.
- `wandb_identity(experiment)`: `group`, `name` and `tags` for `wandb.init`. A Hydra multirun job
  is grouped by experiment and sweep (`<experiment>/<sweep dir name>`, tags `sweep:<name>`), named
  by its job number and overrides; a single run is grouped by experiment.
- `read_offline_run(run_dir)`: the keys, group, job type, tags and files recorded in the offline
  `.wandb` files under a run directory (W&B's LevelDB-style log of protobuf records), so tests and
  users can check what a run holds without a W&B server.
"""

from __future__ import annotations

import json
import logging
import struct
from pathlib import Path
from typing import Any

from ignav.errors import IgnavError

log = logging.getLogger(__name__)


# ------------------------------------------------------------------------------------------------
# Grouping
# ------------------------------------------------------------------------------------------------


def wandb_identity(experiment: str | None, hydra_cfg=None) -> dict[str, Any]:
    """wandb.init group/name/tags for this job (`hydra_cfg`: HydraConfig, read when None)."""
    if hydra_cfg is None:
        try:
            from hydra.core.hydra_config import HydraConfig

            hydra_cfg = HydraConfig.get()
        except Exception:
            hydra_cfg = None
    experiment = str(experiment or "default")
    out: dict[str, Any] = {"group": experiment, "tags": [experiment]}
    if hydra_cfg is None or not str(hydra_cfg.mode).endswith("MULTIRUN"):
        return out
    sweep_dir = Path(str(hydra_cfg.sweep.dir))
    sweep, num = sweep_dir.name, hydra_cfg.job.get("num")
    swept = swept_override_keys(sweep_dir)
    job = [str(o) for o in (hydra_cfg.get("overrides") or {}).get("task") or []]
    mine = [o for o in job if o.split("=", 1)[0].lstrip("+~") in swept]
    out["group"] = f"{experiment}/{sweep}"
    out["tags"] = [experiment, f"sweep:{sweep}"]
    out["name"] = f"{sweep}/{num}" + (f" {','.join(mine)}" if mine else "")
    return out


def swept_override_keys(sweep_dir: Path) -> set[str]:
    """Keys a multirun sweeps, from its `multirun.yaml`: `k=a,b` / range/choice overrides, params."""
    from omegaconf import OmegaConf

    try:
        h = OmegaConf.to_container(OmegaConf.load(sweep_dir / "multirun.yaml"), resolve=False)
        h = h.get("hydra") or {}
    except Exception:  # not written (yet), or unreadable: no names
        return set()
    keys = set()
    for item in (h.get("overrides") or {}).get("task") or []:
        key, _, value = str(item).partition("=")
        if _top_level_comma(value) or value.startswith(("range(", "choice(", "interval(")):
            keys.add(key.lstrip("+~"))
    keys |= {str(k) for k in ((h.get("sweeper") or {}).get("params") or {})}
    return keys


def _top_level_comma(value: str) -> bool:
    """Whether a Hydra override value is a sweep `a,b` (a comma outside brackets and quotes)."""
    depth, quote = 0, ""
    for ch in value:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            return True
    return False


# ------------------------------------------------------------------------------------------------
# Panels
# ------------------------------------------------------------------------------------------------


def log_run_panels(wandb_run, run_dir) -> list[str]:
    """Log the report's tables and plots of `run_dir` to `wandb_run`; return the keys logged."""
    import wandb

    from ignav.report import layouts, plots
    from ignav.report.runs import read_run

    try:
        run = read_run(run_dir)
    except IgnavError as err:
        log.warning("W&B report panels skipped for %s: %s", run_dir, err)
        return []
    payload: dict[str, Any] = {}
    if run.offline:
        cols, data = layouts.table3(run.offline)
        payload["report/table3"] = wandb.Table(columns=cols, data=data)
        cols = ["path_type", "difficulty", "accuracy", "steps"]
        payload["report/offline_accuracy"] = wandb.Table(
            columns=cols, data=[[r[c] for c in cols] for r in run.offline]
        )
    if run.windows:
        cols = list(run.windows[0])
        payload["report/window_accuracy"] = wandb.Table(
            columns=cols, data=[[r[c] for c in cols] for r in run.windows]
        )
        fig = plots.window_figure(run.windows, "Offline accuracy per window index (test)")
        payload["report/window_plot"] = wandb.Image(_pil(plots.png_bytes(fig)))
    if run.online:
        from ignav.eval.tables import csv_columns

        cols, data = layouts.table2(run.online)
        payload["report/table2"] = wandb.Table(columns=cols, data=data)
        cols = csv_columns()
        payload["report/online"] = wandb.Table(
            columns=cols,
            data=[[agent, *[r.get(c) for c in cols[1:]]] for agent, rows in run.online.items()
                  for r in rows],
        )  # fmt: skip
        bars = [(agent, plots.taxonomy_counts(rows)) for agent, rows in run.online.items()]
        cols, data = layouts.taxonomy(bars)
        payload["report/taxonomy"] = wandb.Table(columns=cols, data=data)
        payload["report/taxonomy_plot"] = wandb.Image(
            _pil(plots.png_bytes(plots.taxonomy_figure(bars)))
        )
    if payload:
        wandb_run.log(payload)
    return sorted(payload)


def _pil(png: bytes):
    import io

    from PIL import Image

    return Image.open(io.BytesIO(png))


# ------------------------------------------------------------------------------------------------
# Offline run files
# ------------------------------------------------------------------------------------------------

_BLOCK = 32768
_HEADER = 7  # file header (":W&B", magic, version) and each chunk header (crc, length, type)


def _records(raw: bytes) -> list[bytes]:
    out, buf, pos = [], b"", _HEADER
    while pos + _HEADER <= len(raw):
        left = _BLOCK - pos % _BLOCK
        if left < _HEADER:
            pos += left  # block trailer padding
            continue
        _crc, length, kind = struct.unpack("<IHB", raw[pos : pos + _HEADER])
        if length == 0 and kind == 0:
            pos += left
            continue
        data = raw[pos + _HEADER : pos + _HEADER + length]
        pos += _HEADER + length
        if kind == 1:  # full
            out.append(data)
        elif kind == 2:  # first
            buf = data
        elif kind == 3:  # middle
            buf += data
        elif kind == 4:  # last
            out.append(buf + data)
            buf = b""
    return out


def read_offline_run(run_dir) -> dict[str, Any]:
    """{keys, group, job_type, tags, name, files, runs, config} of every offline W&B run under
    `run_dir` (`config`: the run config, top-level key -> value).

    `keys` are the logged history/summary keys with media sub-fields folded (`report/table2`, not
    `report/table2/_type`).
    """
    from wandb.proto import wandb_internal_pb2 as pb

    files = sorted(Path(run_dir).glob("**/offline-run-*/*.wandb"))
    if not files:
        raise IgnavError(f"{run_dir}: no offline W&B run (wandb/offline-run-*/run-*.wandb)")
    out: dict[str, Any] = {"keys": set(), "files": set(), "tags": set(), "runs": len(files),
                           "config": {}}  # fmt: skip
    media_fields = {"_type", "path", "sha256", "size", "ncols", "nrows", "artifact_path",
                    "_latest_artifact_path", "log_mode", "filenames", "width", "height", "format",
                    "count", "captions", "grouping"}  # fmt: skip
    for f in files:
        for data in _records(f.read_bytes()):
            rec = pb.Record()
            try:
                rec.ParseFromString(data)
            except Exception:
                continue
            kind = rec.WhichOneof("record_type")
            if kind == "run":
                out["group"], out["job_type"] = rec.run.run_group, rec.run.job_type
                out["name"] = rec.run.display_name
                out["tags"] |= set(rec.run.tags)
                _read_config(rec.run.config.update, out["config"])
            elif kind in ("history", "summary"):
                items = rec.history.item if kind == "history" else rec.summary.update
                for item in items:
                    key = item.key or "/".join(item.nested_key)
                    head, _, last = key.rpartition("/")
                    out["keys"].add(head if head and last in media_fields else key)
            elif kind == "files":
                out["files"] |= {x.path for x in rec.files.files}
            elif kind == "config":
                _read_config(rec.config.update, out["config"])
    return out


def _read_config(items, into: dict) -> None:
    """Run-config items (the run record's, then later updates) into `into`: key -> value."""
    for item in items:
        key = item.key or "/".join(item.nested_key)
        value = json.loads(item.value_json)
        # W&B wraps each run-config value as {"value": ...} (with "desc").
        into[key] = value["value"] if isinstance(value, dict) and "value" in value else value
