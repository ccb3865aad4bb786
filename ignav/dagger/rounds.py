"""DAgger's plan: the β schedule, the run folder's layout, its fingerprint, and each round's episodes.

A DAgger run lives in one folder (`dagger.dir`):

    dagger.json                 the fingerprint and the settings it was taken over (written first)
    data/train.zarr/            the aggregate, a folder of stores the trajectory reader opens as one:
        r000-*.zarr               links to the expert store (round 0; never written to)
        r001-shard-00000-of-00002.zarr ...   each round's shards (`shard.group` = dagger-r001)
    data/val.zarr, test.zarr    links to the expert dataset's val and test stores
    rounds/r001/view/train.zarr links to that round's shards only (its own labels, for label fit)
    rounds/r001/train/          the ignav.train run of that round (checkpoints, config.yaml)
    rounds/r001/eval/           the online evaluation on the val split
    rounds/r001/round.json      the round's row of the table, written last: the round is done
    dagger_rounds.{csv,md,png}  the per-round table and plot

The fingerprint covers every setting that changes what a round holds (scenes, quotas, seeds,
expert, β schedule, shard count, model, training, evaluation, the expert store's own fingerprint),
but not the number of rounds, so a finished run can be extended, nor where caches live; it holds
paths under the data root (`paths.root_dir`) relative to it, so a run folder copied under another
IGNAV_ROOT resumes there (runs fingerprinted before, with absolute paths, keep theirs). A folder
with another fingerprint is refused with the settings that differ. The one difference accepted is an explicit
β schedule (`dagger.beta.schedule`) that extends the saved one (the saved list is a prefix of the
new one, or the other way round): the finished rounds' β are unchanged, so more rounds can follow
with β the old list had no entry for (the marker then records the longer list).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from ignav.data.store import TrajectoryStore, store_paths
from ignav.errors import IgnavError
from ignav.io import atomic_file, portable_paths
from ignav.sim.episodes import Episode, sample_episodes
from ignav.sim.scenes import Scene
from ignav.task import DIFFICULTIES, PATH_TYPES

FORMAT = "ignav-dagger"
VERSION = 1
CATEGORIES = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES]


def beta_schedule(beta, rounds: int) -> list[float]:
    """β_r for rounds r = 1..rounds: `beta.schedule` if given, else start * decay**r; in [0, 1]."""
    explicit = beta.get("schedule")
    if explicit is not None:
        values = [float(b) for b in explicit]
        if len(values) < rounds:
            raise IgnavError(
                f"dagger.beta.schedule={values} names {len(values)} rounds but dagger.rounds="
                f"{rounds}; give one β per round"
            )
        values = values[:rounds]
        source = "dagger.beta.schedule"
    else:
        start, decay = float(beta.start), float(beta.decay)
        values = [start * decay**r for r in range(1, rounds + 1)]
        source = f"dagger.beta.start={start:g} x dagger.beta.decay={decay:g}^r"
    for r, b in enumerate(values, start=1):
        if not (np.isfinite(b) and 0.0 <= b <= 1.0):
            raise IgnavError(
                f"{source} gives β_{r}={b:g} outside [0, 1] (β is the probability that the "
                "expert acts); choose start and decay in [0, 1] or a schedule of probabilities"
            )
    return values


# ---------------------------------------------------------------------------- layout
def layout(root: Path) -> dict[str, Path]:
    """The run folder's fixed paths."""
    data = root / "data"
    return {
        "root": root,
        "marker": root / "dagger.json",
        "data": data,
        "train": data / "train.zarr",
        "rounds": root / "rounds",
    }


def round_dir(root: Path, r: int) -> Path:
    return root / "rounds" / f"r{r:03d}"


def shard_path(root: Path, r: int, index: int, count: int) -> Path:
    """Round r's shard `index` of `count` inside the aggregate."""
    return layout(root)["train"] / f"r{r:03d}-shard-{index:05d}-of-{count:05d}.zarr"


def round_group(r: int) -> str:
    """The `shard.group` of round r's shards."""
    return f"dagger-r{r:03d}"


def link(target: Path, name: Path) -> None:
    """A symbolic link `name` -> `target` (replaced atomically if it points elsewhere)."""
    target = Path(target).resolve()
    if name.is_symlink() and Path(os.readlink(name)) == target:
        return
    name.parent.mkdir(parents=True, exist_ok=True)
    tmp = name.with_name(f".{name.name}.link-{os.getpid()}")
    if tmp.is_symlink():
        tmp.unlink()
    os.symlink(target, tmp)
    os.replace(tmp, name)


def link_base(root: Path, base_dir: Path, train_store: Path) -> None:
    """Round 0 of the aggregate: links to the expert train store (or its shards), val and test."""
    paths = layout(root)
    for p in store_paths(train_store):
        link(p, paths["train"] / ("r000-expert.zarr" if p == train_store else f"r000-{p.name}"))
    for split in ("val", "test"):
        if (base_dir / f"{split}.zarr").exists():
            link(base_dir / f"{split}.zarr", paths["data"] / f"{split}.zarr")


def link_round_view(root: Path, r: int) -> Path:
    """rounds/rNNN/view/ whose train.zarr holds only round r's stores, and val.zarr; returns it."""
    paths = layout(root)
    view = round_dir(root, r) / "view"
    prefix = f"r{r:03d}-"
    for p in sorted(paths["train"].iterdir()):
        if p.name.startswith(prefix) and p.name.endswith(".zarr"):
            link(p.resolve() if p.is_symlink() else p, view / "train.zarr" / p.name)
    if (paths["data"] / "val.zarr").exists():
        link(paths["data"] / "val.zarr", view / "val.zarr")
    return view


# ---------------------------------------------------------------------------- fingerprint
_VOLATILE = (
    "paths", "hydra", "logger", "callbacks", "device", "task_name", "experiment_name", "progress",
    "dagger.rounds", "dagger.workers", "dagger.launcher", "dagger.submitit", "dagger.dir",
    "dagger.batch_size", "dagger.test_rounds", "dagger.test_ks", "dagger.test_episodes",
    "dagger.store", "data.dir", "datamodule.dir",
    "trainer.default_root_dir", "trainer.enable_progress_bar", "features_batch_size",
    "torch_threads",
)  # fmt: skip


# Where caches live: what they hold is keyed by their own hashes, so never part of a fingerprint.
_CACHES = ("datamodule.distance_cache_dir",)


def run_spec(cfg, base_fingerprints: list, ckpt: str | None, legacy: bool = False) -> dict:
    """The plain settings a DAgger run's rounds depend on (its fingerprint is taken over these):
    no cache location, and every path under the data root (`paths.root_dir`) relative to it, so a
    run copied under another IGNAV_ROOT resumes. `legacy`: the settings as fingerprinted before
    (absolute paths and the distance cache's folder), which runs started then still match."""
    spec = OmegaConf.to_container(cfg, resolve=True)
    for key in _VOLATILE + (() if legacy else _CACHES):
        node, *rest = key.split(".")
        if not rest:
            spec.pop(node, None)
        elif isinstance(spec.get(node), dict):
            spec[node].pop(rest[0], None)
    spec["dagger"]["beta"] = dict(spec["dagger"]["beta"])
    spec["base_store"] = base_fingerprints
    spec["round0_ckpt"] = _file_identity(ckpt) if ckpt else None
    spec["format"] = {"name": FORMAT, "version": VERSION}
    return spec if legacy else portable_paths(spec, str(cfg.paths.root_dir))


def _file_identity(path: str) -> dict:
    p = Path(path)
    h = hashlib.blake2b(digest_size=8)
    with open(p, "rb") as f:
        h.update(f.read(1 << 20))
    return {"path": str(p.resolve()), "size": p.stat().st_size, "head": h.hexdigest()}


def moved_path(root: Path, recorded: str) -> str:
    """A path a round recorded (its checkpoint, absolute) as found in the run folder `root`, which
    may have been moved or copied since: the same `rounds/...` path under `root` where it exists,
    else `recorded` as it is."""
    p = Path(recorded)
    if "rounds" not in p.parts:
        return recorded
    i = len(p.parts) - 1 - p.parts[::-1].index("rounds")
    here = Path(root).absolute().joinpath(*p.parts[i:])
    return str(here) if here.exists() else recorded


def fingerprint_of(spec: dict) -> str:
    return hashlib.blake2b(json.dumps(spec, sort_keys=True).encode(), digest_size=8).hexdigest()


def _flat(d, prefix="") -> dict:
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def check_marker(root: Path, spec: dict, legacy: dict | None = None) -> dict | None:
    """The settings of the run `root` holds when it is this run (resume): `spec`, or `legacy` for
    a run fingerprinted before fingerprints held paths relative to the root (it keeps its
    fingerprint); None if the run is new; IgnavError for another one."""
    marker = layout(root)["marker"]
    if not root.exists() or (root.is_dir() and not any(root.iterdir())):
        return None
    if not marker.is_file():
        raise IgnavError(
            f"dagger.dir={root} exists and is not a DAgger run folder (no dagger.json); choose a "
            "new dagger.dir or remove it yourself"
        )
    try:
        saved = json.loads(marker.read_text())
    except (OSError, ValueError) as err:
        raise IgnavError(f"{marker} is unreadable ({err}); choose a new dagger.dir") from None
    for mine in (spec, legacy) if legacy is not None else (spec,):
        if saved.get("fingerprint") == fingerprint_of(mine):
            return mine
        if schedule_change(saved.get("spec", {}), mine) is not None:
            return mine
    old, new = _flat(saved.get("spec", {})), _flat(spec)
    diffs = [
        f"{k}: {old.get(k, '<unset>')!r} there, {new.get(k, '<unset>')!r} now"
        for k in sorted(set(old) | set(new))
        if old.get(k, "<unset>") != new.get(k, "<unset>")
    ]
    raise IgnavError(
        f"dagger.dir={root} holds DAgger rounds of a different configuration ("
        + "; ".join(diffs[:3])
        + (f"; and {len(diffs) - 3} more" if len(diffs) > 3 else "")
        + "); rerun with its settings, or choose a new dagger.dir"
    )


def _schedule(spec: dict):
    return ((spec.get("dagger") or {}).get("beta") or {}).get("schedule")


def schedule_change(saved: dict, spec: dict) -> str | None:
    """ "longer"/"shorter" if `spec` differs from `saved` only by an explicit β schedule that
    extends or is a prefix of the saved one (the rounds both name keep their β), else None."""
    old, new = _schedule(saved), _schedule(spec)
    if not (isinstance(old, list) and isinstance(new, list)) or old == new:
        return None
    n = min(len(old), len(new))
    if [float(b) for b in old[:n]] != [float(b) for b in new[:n]]:
        return None

    def without(d: dict) -> dict:
        d = json.loads(json.dumps(d))
        d["dagger"]["beta"].pop("schedule")
        return d

    if fingerprint_of(without(saved)) != fingerprint_of(without(spec)):
        return None
    return "longer" if len(new) > len(old) else "shorter"


def saved_spec(root: Path) -> dict:
    """The settings recorded in the run folder's marker."""
    return json.loads(layout(root)["marker"].read_text()).get("spec", {})


def write_marker(root: Path, spec: dict) -> None:
    marker = layout(root)["marker"]
    marker.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(marker) as tmp:
        tmp.write_text(json.dumps({"fingerprint": fingerprint_of(spec), "spec": spec}, indent=1))


def base_fingerprints(store: TrajectoryStore) -> list:
    """What identifies the expert store: each of its shards' collection fingerprint."""
    return [s.attrs.get("fingerprint") or str(s.path.resolve()) for s in store.shards]


# ---------------------------------------------------------------------------- episodes
def round_episodes(scene: Scene, nav, quota: int, seed: int, r: int, scene_seed: int):
    """Fresh episodes of one train scene for round r: `quota` per path type x difficulty.

    Seeded from (data seed, round, scene seed), so every round draws new ones and a shard's
    episodes do not depend on the worker count.
    """
    ss = np.random.SeedSequence([int(seed), int(r), int(scene_seed), 0x64616767])  # "dagg"
    sample_seed = int(ss.generate_state(1)[0])
    try:
        episodes = sample_episodes(scene, nav, {c: quota for c in CATEGORIES}, seed=sample_seed)
    except IgnavError as err:
        raise IgnavError(
            f"{err}; in this config those are dagger.episodes_per_category and "
            "sim.scene.min_size/max_size"
        ) from None
    return [_renamed(ep, f"r{r:03d}-{scene_seed}-{i:05d}") for i, ep in enumerate(episodes)]


def _renamed(ep: Episode, episode_id: str) -> Episode:
    import dataclasses

    return dataclasses.replace(ep, episode_id=episode_id)


def shard_scenes(scene_seeds: list[int], count: int) -> list[list[int]]:
    """Contiguous scene ranges per shard (as collect splits a split)."""
    return [[int(s) for s in c] for c in np.array_split(np.array(scene_seeds, np.int64), count)]
