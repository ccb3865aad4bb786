"""`python -m ignav.collect`: run the GridHouse expert over a split's scenes and write a trajectory store.

Per scene (one worker task): sample `episodes_per_category` episodes for each (path type, difficulty)
with the simulator's sampler, run the shortest-path follower on each (with optional exploration
noise: a random non-STOP action with probability `data.expert.noise`, after which the expert
re-plans from wherever it ended up), and keep the successful ones. Failed episodes are counted and
replaced by fresh samples (a few rounds at most), so every category meets its quota whenever the
expert can (`data.expert.keep_failed=true` keeps them instead, with expert_success false). Each
frame is the view *before* acting, the action taken, the expert's label in that state, the pose,
whether the action was blocked, and the env's Habitat reward for it.

Everything random is seeded from (data.seed, scene seed), so a scene's episodes do not depend on the
worker count or order. Finished scenes land as files in a work folder beside the output, which a
rerun reuses (resume); the store is assembled in a temp sibling and renamed into place, then the
work folder is removed. A rerun with an unchanged spec finds the store up to date and does nothing.
Scenes are split into contiguous shards (`shard=i num_shards=n`), written as
`<out>/shard-0000i-of-0000n.zarr`: a folder the reader opens as one dataset.
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing as mp
import os
import shutil
import sys
import time
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ignav.data.store import STORE_VERSION, TrajectoryStore, TrajectoryStoreWriter, shard_name
from ignav.errors import IgnavError, exit_on_error
from ignav.io import atomic_dir, atomic_file
from ignav.sim.agent import ACTION_NAMES, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT
from ignav.sim.env import GridHouseEnv, load_scene
from ignav.sim.episodes import (
    DIFFICULTIES,
    PATH_TYPES,
    Episode,
    load_episodes,
    sample_episodes,
    save_episodes,
)
from ignav.sim.experts import expert_from_spec, expert_spec
from ignav.sim.scenes import scene_config, scene_id_of

log = logging.getLogger(__name__)
SPLITS = ("train", "val", "test")
RESAMPLE_ROUNDS = 5  # rounds of fresh samples that replace failed expert episodes


# ---------------------------------------------------------------------------- job description
def _job_spec(cfg: DictConfig, split: str) -> dict:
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


def _fingerprint(spec: dict) -> str:
    return hashlib.blake2b(json.dumps(spec, sort_keys=True).encode(), digest_size=8).hexdigest()


def _make_env(spec: dict):

    sim, size = spec["sim"], spec["image_size"]
    return GridHouseEnv(
        width=size,
        height=size,
        hfov_deg=sim.get("hfov_deg", 90.0),
        step_limits=sim.get("step_limits"),
        success_distance=sim.get("success_distance", 1.0),
        scene_cfg=scene_config(sim),
        camera_height=sim.get("camera_height", 1.25),
    )


# ---------------------------------------------------------------------------- one scene
def run_expert(
    env,
    episode,
    noise: float,
    rng: np.random.Generator,
    stop_radius: float = 0.25,
    spec: dict | None = None,
):
    """Roll the expert (`spec`: data.expert, default the oracle) out on one episode; returns
    (per-frame dict of lists, final info, goal rgb)."""
    obs, info = env.reset(options={"episode": episode})
    follower = expert_from_spec(spec, env, episode, stop_radius)
    collided = False
    frames = {k: [] for k in ("rgb", "action", "expert_action", "position", "heading")}
    frames.update(collided=[], reward=[])
    random_actions = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)  # never STOP: that would end the episode
    while True:
        state = env.state
        expert = follower.next_action(state, collided)
        action = expert
        if noise > 0 and rng.random() < noise:
            action = random_actions[int(rng.integers(len(random_actions)))]
            follower.reset()  # re-plan from the perturbed state, even if it had arrived
        frames["rgb"].append(obs["rgb"])
        frames["position"].append(state.position)
        frames["heading"].append(state.heading)
        frames["expert_action"].append(expert)
        frames["action"].append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        collided = info["collided"]
        frames["collided"].append(collided)
        frames["reward"].append(reward)
        if terminated or truncated:
            return frames, info, obs["goal_rgb"]


def _scene_rngs(seed: int, scene_seed: int) -> tuple[int, np.random.SeedSequence]:
    ss = np.random.SeedSequence([seed, scene_seed, 0x636F6C6C])  # "coll"
    sample_seed = int(ss.generate_state(1)[0])
    return sample_seed, ss


def collect_scene(spec: dict, scene_seed: int) -> dict[str, np.ndarray]:
    """Expert episodes of one scene as flat arrays (episode columns, frames, goals, attempt counts)."""
    env = _make_env(spec)
    scene, nav = load_scene(scene_id_of(scene_seed), env.scene_cfg)
    sample_seed, ss = _scene_rngs(spec["seed"], scene_seed)
    noise_rngs = ss.spawn(1)[0]
    categories = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES]
    need = {c: spec["quota"] for c in categories}
    attempts = {c: 0 for c in categories}
    successes = {c: 0 for c in categories}
    kept: list[tuple] = []
    seen = set()
    for rnd in range(RESAMPLE_ROUNDS):
        quotas = {c: n for c, n in need.items() if n > 0}
        if not quotas:
            break
        try:
            episodes = sample_episodes(scene, nav, quotas, seed=sample_seed + rnd)
        except IgnavError as err:
            raise IgnavError(
                f"{err}; in this config those are data.episodes_per_category.{spec['split']} "
                "and sim.scene.min_size/max_size"
            ) from None
        for ep in episodes:
            pair = (ep.start_position, ep.start_heading, ep.goal_position, ep.goal_heading)
            if pair in seen:  # a later round may redraw an episode that already failed
                continue
            seen.add(pair)
            rng = np.random.default_rng(noise_rngs.spawn(1)[0])
            frames, info, goal_rgb = run_expert(
                env, ep, float(spec["expert"]["noise"]), rng, spec["expert"]["stop_radius"],
                spec["expert"],
            )  # fmt: skip
            cat = ep.category
            attempts[cat] += 1
            successes[cat] += bool(info["success"])
            if info["success"] or spec["expert"]["keep_failed"]:
                kept.append((ep, frames, info, goal_rgb))
                need[cat] -= 1
    short = {c: n for c, n in need.items() if n > 0}
    if short and not spec["expert"]["keep_failed"]:
        what = ", ".join(f"{p}/{d}: {n} short" for (p, d), n in short.items())
        log.warning("%s: the expert failed too often to fill the quotas (%s)", scene.scene_id, what)
    # Fixed order (category, then sampling order) so results never depend on timing.
    order = {c: i for i, c in enumerate(categories)}
    kept.sort(key=lambda item: order[item[0].category])
    return _pack(scene_seed, kept, attempts, successes, categories, spec["image_size"])


def _pack(scene_seed, kept, attempts, successes, categories, size) -> dict[str, np.ndarray]:
    """Flatten a scene's episodes into arrays (the work file, and the writer's input)."""
    out: dict[str, np.ndarray] = {}
    e = len(kept)
    eps = [k[0] for k in kept]
    out["ep/episode_id"] = np.array([f"{scene_seed}-{i:05d}" for i in range(e)], dtype=np.str_)
    out["ep/scene_id"] = np.array([ep.scene_id for ep in eps], dtype=np.str_)
    out["ep/path_type"] = np.array([ep.path_type for ep in eps], dtype=np.str_)
    out["ep/difficulty"] = np.array([ep.difficulty for ep in eps], dtype=np.str_)
    out["ep/geodesic_distance"] = np.array([ep.geodesic_distance for ep in eps], np.float32)
    out["ep/euclidean_distance"] = np.array([ep.euclidean_distance for ep in eps], np.float32)
    out["ep/num_steps"] = np.array([len(k[1]["action"]) for k in kept], np.int32)
    out["ep/expert_success"] = np.array([bool(k[2]["success"]) for k in kept], bool)
    out["ep/expert_spl"] = np.array([k[2]["spl"] for k in kept], np.float32)
    out["ep/expert_path_length"] = np.array([k[2]["path_length"] for k in kept], np.float32)
    out["ep/start_position"] = np.array([ep.start_position for ep in eps], np.float32).reshape(e, 2)
    out["ep/start_heading"] = np.array([ep.start_heading for ep in eps], np.float32)
    out["goal/rgb"] = np.array([k[3] for k in kept], np.uint8).reshape(e, size, size, 3)
    out["goal/position"] = np.array([ep.goal_position for ep in eps], np.float32).reshape(e, 2)
    out["goal/heading"] = np.array([ep.goal_heading for ep in eps], np.float32)
    # Exact episode definitions for the Habitat json (float64, as sampled).
    out["def/start_position"] = np.array([ep.start_position for ep in eps], np.float64).reshape(
        e, 2
    )
    out["def/goal_position"] = np.array([ep.goal_position for ep in eps], np.float64).reshape(e, 2)
    out["def/headings"] = np.array([(ep.start_heading, ep.goal_heading) for ep in eps]).reshape(
        e, 2
    )
    out["def/distances"] = np.array(
        [(ep.geodesic_distance, ep.euclidean_distance) for ep in eps]
    ).reshape(e, 2)
    dtypes = {
        "rgb": np.uint8,
        "action": np.int8,
        "expert_action": np.int8,
        "position": np.float32,
        "heading": np.float32,
        "collided": bool,
        "reward": np.float32,
    }
    for name, dtype in dtypes.items():
        values = [v for k in kept for v in k[1][name]]
        arr = np.array(values, dtype=dtype)
        if name == "rgb":
            arr = arr.reshape(-1, size, size, 3)
        elif name == "position":
            arr = arr.reshape(-1, 2)
        out[f"frame/{name}"] = arr
    out["attempts"] = np.array([attempts[c] for c in categories], np.int64)
    out["successes"] = np.array([successes[c] for c in categories], np.int64)
    return out


def _scene_task(args: tuple[dict, int, str]) -> tuple[int, int]:
    """Worker: collect one scene into its work file (atomically); returns (scene seed, episodes)."""
    spec, scene_seed, path = args
    result = collect_scene(spec, scene_seed)
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **result)
    return scene_seed, len(result["ep/episode_id"])


# ---------------------------------------------------------------------------- the split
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
        return out, out, 0, 1
    if (out / "zarr.json").exists():
        raise IgnavError(f"{out} is a single (unsharded) store; remove it before collecting shards")
    return out, out / shard_name(shard, count), shard, count


def _command(cfg: DictConfig, split: str, shard: int, count: int) -> str:
    cmd = f"python -m ignav.collect data={cfg.data.name} split={split}"
    return cmd + (f" shard={shard} num_shards={count}" if count > 1 else "")


def collect_split(cfg: DictConfig, split: str) -> Path:
    """Collect one split (or one shard of it) as configured; returns the dataset path to open."""
    dataset, store_path, shard, count = _out_paths(cfg, split)
    spec = _job_spec(cfg, split)
    all_seeds = spec["scene_seeds"]
    # Contiguous scene ranges per shard, so a shard is a slice of the split's seed range.
    chunks = np.array_split(np.array(all_seeds, dtype=np.int64), count)
    spec["scene_seeds"] = [int(s) for s in chunks[shard]]
    spec["shard"] = {"index": shard, "count": count}
    if not spec["scene_seeds"]:
        log.warning("shard %d of %d has no scenes (the split has %d)", shard, count, len(all_seeds))
    fingerprint = _fingerprint(spec)
    progress = bool(cfg.get("progress", True))
    if _up_to_date(store_path, fingerprint):
        print(f"{store_path} is up to date (same config); nothing to do")
        _write_dataset_outputs(dataset, store_path, count, progress)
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
    _write_dataset_outputs(dataset, store_path, count, progress)
    return dataset


def _up_to_date(store_path: Path, fingerprint: str) -> bool:
    if not (store_path / "zarr.json").exists():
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
            with np.load(work / f"scene-{seed}.npz") as z:
                part = {k: z[k] for k in z.files}
            attempts += part["attempts"]
            successes += part["successes"]
            writer.append(
                {k[3:]: v for k, v in part.items() if k.startswith("ep/")},
                {k[6:]: v for k, v in part.items() if k.startswith("frame/")},
                {k[5:]: v for k, v in part.items() if k.startswith("goal/")},
            )
            for i, eid in enumerate(part["ep/episode_id"]):
                sp, gp = part["def/start_position"][i], part["def/goal_position"][i]
                sh, gh = part["def/headings"][i]
                geo, euc = part["def/distances"][i]
                episodes.append(
                    Episode(
                        str(eid),
                        str(part["ep/scene_id"][i]),
                        (float(sp[0]), float(sp[1])),
                        float(sh),
                        (float(gp[0]), float(gp[1])),
                        float(gh),
                        float(geo),
                        float(euc),
                        str(part["ep/path_type"][i]),
                        str(part["ep/difficulty"][i]),
                    )
                )
        writer.root.attrs["expert_attempts"] = {
            c: {"attempted": int(a), "succeeded": int(s)}
            for c, a, s in zip(categories, attempts, successes)
        }
        writer.finalize()
    save_episodes(
        store_path.with_suffix(".json.gz"),
        episodes,
        goal_radius=float(spec["sim"].get("success_distance", 1.0)),
    )


# ---------------------------------------------------------------------------- summary
def summarize(store: TrajectoryStore) -> dict:
    """Per-category counts and expert success (paper Table 1), lengths, action histogram."""
    ep = store.episodes
    attempts: dict[str, dict[str, int]] = {}
    for shard in store.shards:
        for cat, v in shard.attrs.get("expert_attempts", {}).items():
            a = attempts.setdefault(cat, {"attempted": 0, "succeeded": 0})
            a["attempted"] += v["attempted"]
            a["succeeded"] += v["succeeded"]
    per_cat = {}
    for p in PATH_TYPES:
        for d in DIFFICULTIES:
            mask = (ep["path_type"] == p) & (ep["difficulty"] == d)
            att = attempts.get(f"{p}/{d}", {"attempted": 0, "succeeded": 0})
            per_cat[f"{p}/{d}"] = {
                "episodes": int(mask.sum()),
                "expert_attempted": att["attempted"],
                "expert_succeeded": att["succeeded"],
                "expert_success": att["succeeded"] / att["attempted"] if att["attempted"] else None,
                "mean_length": float(ep["num_steps"][mask].mean()) if mask.any() else None,
                "mean_spl": float(ep["expert_spl"][mask].mean()) if mask.any() else None,
            }
    actions = np.zeros(len(ACTION_NAMES), np.int64)
    for start in range(0, store.num_frames, 65536):  # chunked: never the whole column at once
        part = store.read_frames("action", start, min(start + 65536, store.num_frames))
        actions += np.bincount(part.astype(np.int64), minlength=len(ACTION_NAMES))
    lengths = {d: ep["num_steps"][ep["difficulty"] == d].tolist() for d in DIFFICULTIES}
    total_att = sum(a["attempted"] for a in attempts.values())
    total_ok = sum(a["succeeded"] for a in attempts.values())
    return {
        "store": str(store.path),
        "episodes": store.num_episodes,
        "frames": store.num_frames,
        "scenes": len(np.unique(ep["scene_id"])),
        "expert_success": total_ok / total_att if total_att else None,
        "expert_failed_dropped": total_att - total_ok,
        "mean_episode_length": float(ep["num_steps"].mean()) if store.num_episodes else None,
        "categories": per_cat,
        "actions": {name: int(n) for name, n in zip(ACTION_NAMES, actions)},
        "lengths": lengths,
    }


def _fmt(v, pct: bool = False, spl: bool = False) -> str:
    if v is None:
        return "-"
    if pct:
        return f"{100 * v:.1f}%"
    if isinstance(v, float):
        return f"{v:.3f}" if spl else f"{v:.1f}"
    return str(v)


def summary_markdown(summary: dict) -> str:
    """The summary as markdown tables."""
    lines = [
        f"# Expert trajectories: {summary['store']}",
        "",
        f"{summary['episodes']} episodes, {summary['frames']} frames, {summary['scenes']} scenes; "
        f"mean episode length {_fmt(summary['mean_episode_length'])} steps; expert success "
        f"{_fmt(summary['expert_success'], True)} ({summary['expert_failed_dropped']} failed "
        "episodes dropped)",
        "",
        "| path type | difficulty | episodes | expert success | mean length | expert SPL |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for cat, v in summary["categories"].items():
        p, d = cat.split("/")
        lines.append(
            f"| {p} | {d} | {v['episodes']} | {_fmt(v['expert_success'], True)} "
            f"({v['expert_succeeded']}/{v['expert_attempted']}) | {_fmt(v['mean_length'])} | "
            f"{_fmt(v['mean_spl'], spl=True)} |"
        )
    total = sum(summary["actions"].values()) or 1
    lines += ["", "| action | frames | share |", "| --- | ---: | ---: |"]
    for name, n in summary["actions"].items():
        lines.append(f"| {name} | {n} | {100 * n / total:.1f}% |")
    return "\n".join(lines) + "\n"


def _plot_lengths(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    lengths = summary["lengths"]
    longest = max((max(v) for v in lengths.values() if v), default=1)
    bins = np.arange(0, longest + 6, 5)
    for d, v in lengths.items():
        if v:
            ax.hist(v, bins=bins, alpha=0.5, label=f"{d} (n={len(v)})")
    ax.set_xlabel("episode length (steps)")
    ax.set_ylabel("episodes")
    ax.set_title("Expert episode lengths per difficulty")
    if any(lengths.values()):
        ax.legend()
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def write_summary(store: TrajectoryStore, stem: Path, echo: bool = True) -> dict:
    """Write `<stem>_summary.{json,md,png}` for a store; returns the summary."""
    summary = summarize(store)
    base = stem.with_name(stem.name + "_summary")
    with atomic_file(base.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    text = summary_markdown(summary)
    with atomic_file(base.with_suffix(".md")) as tmp:
        tmp.write_text(text)
    _plot_lengths(summary, base.with_suffix(".png"))
    if echo:
        print(text, end="")
    return summary


def _write_dataset_outputs(dataset: Path, store_path: Path, count: int, echo: bool) -> None:
    """Summary beside this store; for shards, also the whole dataset's once every shard exists."""
    write_summary(TrajectoryStore.open(store_path), store_path.with_suffix(""), echo)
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


@hydra.main(config_path="../conf", config_name="collect", version_base="1.3")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error():
        start = time.time()
        path = collect_split(cfg, cfg.split)
        print(f"collected {path} in {time.time() - start:.1f} s")


if __name__ == "__main__":
    main()
