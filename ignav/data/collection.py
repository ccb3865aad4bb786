"""Collecting a split: the spec and its fingerprint, sharding, worker processes, resume, assembly.

`job_spec` is the plain, JSON-able description of what a split (or shard) holds; its fingerprint
is stored in the store, so a rerun with an unchanged spec finds the store up to date and does
nothing. Each scene is one worker task (ignav.data.expert) whose result lands as a work file in a
folder beside the output, which a rerun reuses (resume); the store is assembled in a temp sibling
and renamed into place, then the work folder is removed. Scenes are split into contiguous shards
(`shard=i num_shards=n`), written as `<out>/shard-0000i-of-0000n.zarr`: a folder the reader opens
as one dataset.
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing as mp
import os
import shutil
import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ignav.data.expert import collect_scene
from ignav.data.packing import unpack_scene, write_scene_file
from ignav.data.store import (
    STORE_FORMAT,
    STORE_VERSION,
    TrajectoryStore,
    TrajectoryStoreWriter,
    shard_name,
)
from ignav.data.summary import write_summary
from ignav.errors import IgnavError
from ignav.io import atomic_dir, atomic_file
from ignav.sim.episodes import Episode, load_episodes, save_episodes
from ignav.sim.experts import expert_spec
from ignav.sim.render import check_camera
from ignav.task import DIFFICULTIES, PATH_TYPES, SPLITS

log = logging.getLogger(__name__)
EPISODE_FILE = "episodes.json.gz"  # inside each store: the Habitat episodes it was collected from


def job_spec(cfg: DictConfig, split: str) -> dict:
    """The plain, JSON-able settings that determine a split's content (and its fingerprint)."""
    if split not in SPLITS:
        raise IgnavError(f"split={split!r}; choose one of {list(SPLITS)}")
    data = cfg.data
    try:
        scenes = data.scenes[split]
        quota = int(data.episodes_per_category[split])
    except Exception:
        raise IgnavError(
            f"data.scenes.{split} and data.episodes_per_category.{split} must be set in the "
            f"dataset config (conf/data/{data.get('name', '<name>')}.yaml)"
        ) from None
    if int(scenes.count) < 1 or quota < 1:
        # An empty store would still be "complete" and replace a good one of the same path.
        raise IgnavError(
            f"data.scenes.{split}.count={scenes.count} and data.episodes_per_category.{split}="
            f"{quota}: a split needs at least one scene and one episode per category"
        )
    sim = OmegaConf.to_container(cfg.sim, resolve=True)
    expert = {"kind": "oracle", "noise": 0.0, "stop_radius": 0.25, "keep_failed": False}
    expert.update(OmegaConf.to_container(data.get("expert", {}), resolve=True))
    if not 0.0 <= float(expert["noise"]) <= 1.0:
        raise IgnavError(f"data.expert.noise={expert['noise']} must be a probability in [0, 1]")
    expert = expert_spec(expert)
    return {
        "version": STORE_VERSION,
        "split": split,
        "seed": int(data.seed),
        "image_size": int(data.image_size),
        "scene_seeds": [int(scenes.seed_start) + i for i in range(int(scenes.count))],
        "quota": quota,
        "sim": sim,
        "expert": expert,
    }


def fingerprint_of(spec: dict) -> str:
    return hashlib.blake2b(json.dumps(spec, sort_keys=True).encode(), digest_size=8).hexdigest()


def _scene_task(args: tuple[dict, int, str]) -> tuple[int, int]:
    """Worker: collect one scene into its work file (atomically); returns (scene seed, episodes)."""
    spec, scene_seed, path = args
    result = collect_scene(spec, scene_seed)
    write_scene_file(path, result)
    return scene_seed, len(result["ep/episode_id"])


def _resolve_workers(workers, jobs: int) -> int:
    if workers in (None, "auto", 0):
        workers = os.cpu_count() or 1
    return max(1, min(int(workers), jobs))


def _out_paths(cfg: DictConfig, split: str) -> tuple[Path, Path, int, int]:
    """(dataset path, this job's store path, shard index, shard count)."""
    out = cfg.get("out") if cfg.get("split") == split else None
    out = Path(out) if out else Path(cfg.data.dir) / f"{split}.zarr"
    shard, count = int(cfg.get("shard", 0)), int(cfg.get("num_shards", 1))
    if count < 1 or not 0 <= shard < count:
        raise IgnavError(f"shard={shard} num_shards={count}: need 0 <= shard < num_shards")
    if count == 1:
        if out.is_dir() and not (out / "zarr.json").exists() and any(out.glob("shard-*.zarr")):
            raise IgnavError(
                f"{out} holds shards of an earlier sharded collection; remove it first or "
                "collect with its num_shards"
            )
        _refuse_foreign_out(out, split)
        return out, out, 0, 1
    if (out / "zarr.json").exists():
        raise IgnavError(f"{out} is a single (unsharded) store; remove it before collecting shards")
    return out, out / shard_name(shard, count), shard, count


def _refuse_foreign_out(out: Path, split: str) -> None:
    """Collect replaces only a store of this split: never a folder or file it did not write."""
    if not out.exists():
        return
    attrs = None
    try:
        attrs = json.loads((out / "zarr.json").read_text()).get("attributes", {})
    except (OSError, ValueError):
        pass
    if attrs is None or attrs.get("format") != STORE_FORMAT:
        raise IgnavError(
            f"out={out} exists and is not a trajectory store; collect would replace it: choose a "
            f"new path (e.g. out={out / f'{split}.zarr'}) or remove it yourself"
        )
    if attrs.get("split") != split:
        raise IgnavError(
            f"out={out} is a store of split {attrs.get('split')!r}, not {split!r}; choose another out"
        )


def _command(cfg: DictConfig, split: str, shard: int, count: int) -> str:
    cmd = f"python -m ignav.collect data={cfg.data.name} split={split}"
    return cmd + (f" shard={shard} num_shards={count}" if count > 1 else "")


def collect_split(cfg: DictConfig, split: str) -> Path:
    """Collect one split (or one shard of it) as configured; returns the dataset path to open."""
    dataset, store_path, shard, count = _out_paths(cfg, split)
    spec = job_spec(cfg, split)
    size, sim = spec["image_size"], spec["sim"]  # a camera the renderer refuses: before any work
    check_camera(size, size, sim.get("hfov_deg", 90.0), sim.get("camera_height", 1.25))
    all_seeds = spec["scene_seeds"]
    # Contiguous scene ranges per shard, so a shard is a slice of the split's seed range.
    chunks = np.array_split(np.array(all_seeds, dtype=np.int64), count)
    spec["scene_seeds"] = [int(s) for s in chunks[shard]]
    spec["shard"] = {"index": shard, "count": count}
    if not spec["scene_seeds"]:
        log.warning("shard %d of %d has no scenes (the split has %d)", shard, count, len(all_seeds))
    fingerprint = fingerprint_of(spec)
    progress = bool(cfg.get("progress", True))
    if _up_to_date(store_path, fingerprint):
        if not _publish_episode_file(store_path, only_if_missing=True):
            print(f"{store_path} is up to date (same config); nothing to do")
        _write_dataset_outputs(dataset, store_path, count, progress, bool(cfg.get("verbose")))
        return dataset

    work = store_path.with_name(f".{store_path.name}.work")
    _prepare_work_dir(work, spec, fingerprint)
    todo = [s for s in spec["scene_seeds"] if not (work / f"scene-{s}.npz").exists()]
    quota_total = spec["quota"] * 6
    total = quota_total * len(spec["scene_seeds"])
    workers = _resolve_workers(cfg.get("workers", "auto"), len(todo))
    tasks = [(spec, s, str(work / f"scene-{s}.npz")) for s in todo]
    desc = f"collect {split}" + (f" shard {shard}/{count}" if count > 1 else "")
    bar = tqdm(
        total=total,
        initial=total - quota_total * len(todo),
        unit="ep",
        desc=desc,
        disable=not progress,
        smoothing=0.1,
    )
    with bar:
        if workers == 1 or not tasks:
            for task in tasks:
                _scene_task(task)
                bar.update(quota_total)
        else:
            # spawn: safe whatever the parent has imported or started (torch threads, Hydra).
            with mp.get_context("spawn").Pool(workers) as pool:
                for _ in pool.imap_unordered(_scene_task, tasks):
                    bar.update(quota_total)
    _assemble(store_path, work, spec, fingerprint, _command(cfg, split, shard, count), cfg)
    shutil.rmtree(work, ignore_errors=True)
    _write_dataset_outputs(dataset, store_path, count, progress, bool(cfg.get("verbose")))
    return dataset


def _up_to_date(store_path: Path, fingerprint: str) -> bool:
    """The store exists with this fingerprint and holds its episode file (older stores do not)."""
    if not (store_path / "zarr.json").exists() or not (store_path / EPISODE_FILE).is_file():
        return False
    try:
        store = TrajectoryStore.open(store_path)
    except IgnavError:
        return False
    return store.attrs.get("fingerprint") == fingerprint


def _prepare_work_dir(work: Path, spec: dict, fingerprint: str) -> None:
    """Reuse a work folder of the same job (resume); otherwise start it afresh."""
    marker = work / "job.json"
    if work.exists():
        try:
            same = json.loads(marker.read_text()).get("fingerprint") == fingerprint
        except (OSError, ValueError):
            same = False
        if same:
            done = len(list(work.glob("scene-*.npz")))
            if done:
                print(f"resuming: {done} of {len(spec['scene_seeds'])} scenes already collected")
            return
        shutil.rmtree(work)
    work.mkdir(parents=True)
    with atomic_file(marker) as tmp:
        tmp.write_text(json.dumps({"fingerprint": fingerprint, "spec": spec}, indent=1))


def _assemble(
    store_path: Path, work: Path, spec: dict, fingerprint: str, command: str, cfg
) -> None:
    """Write the store (temp sibling, renamed into place) and the Habitat json.gz of its episodes."""
    categories = [f"{p}/{d}" for p in PATH_TYPES for d in DIFFICULTIES]
    attempts = np.zeros(len(categories), np.int64)
    successes = np.zeros(len(categories), np.int64)
    episodes: list[Episode] = []
    attrs = {
        "data_name": str(cfg.data.name),
        "split": spec["split"],
        "shard": spec["shard"],
        "command": command,
        "fingerprint": fingerprint,
        "seed": spec["seed"],
        "sim": spec["sim"],
        "expert": spec["expert"],
        "scene_seeds": spec["scene_seeds"],
        "episodes_per_category": spec["quota"],
    }
    with atomic_dir(store_path) as tmp:
        writer = TrajectoryStoreWriter(tmp, spec["image_size"], attrs)
        for seed in spec["scene_seeds"]:
            part = unpack_scene(work / f"scene-{seed}.npz")
            attempts += part.attempts
            successes += part.successes
            writer.append(part.episodes, part.frames, part.goals)
            episodes += part.definitions
        writer.root.attrs["expert_attempts"] = {
            c: {"attempted": int(a), "succeeded": int(s)}
            for c, a, s in zip(categories, attempts, successes)
        }
        # The episode file is built inside the store, so the two are one unit: the copy beside the
        # store is published from it, and rebuilt from it if it is ever lost.
        save_episodes(
            tmp / EPISODE_FILE, episodes, goal_radius=float(spec["sim"].get("success_distance", 1.0))
        )
        writer.finalize()
    _publish_episode_file(store_path)


def _publish_episode_file(store_path: Path, only_if_missing: bool = False) -> bool:
    """Copy the store's own episode file to `<store>.json.gz`; True if it was (re)written."""
    final = store_path.with_suffix(".json.gz")
    if only_if_missing and final.is_file():
        return False
    with atomic_file(final) as tmp:
        shutil.copyfile(store_path / EPISODE_FILE, tmp)
    if only_if_missing:
        print(f"{store_path} is up to date; rebuilt its episode file {final} from the store")
    return True


def _write_dataset_outputs(
    dataset: Path, store_path: Path, count: int, echo: bool, verbose: bool = False
) -> None:
    """Summary beside this store; for shards, also the whole dataset's once every shard exists."""
    write_summary(TrajectoryStore.open(store_path), store_path.with_suffix(""), echo, verbose)
    if count == 1:
        return
    try:
        whole = TrajectoryStore.open(dataset)
    except IgnavError as err:
        print(f"dataset summary waits for the other shards ({err})", file=sys.stderr)
        return
    write_summary(whole, dataset.with_suffix(""), echo=False)
    episodes = [e for p in sorted(dataset.glob("shard-*.json.gz")) for e in load_episodes(p)]
    save_episodes(dataset.with_suffix(".json.gz"), episodes)
