"""The episodes an evaluation runs: which file, loading it with clear errors, seeded samples.

`sample_per_category` draws the evaluated subset (N per path type x difficulty); `picture_sample`
the episodes that get a video and a final-path picture (round-robin over the categories).
Both are seeded and independent of the file's episode order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.check import check_episodes
from ignav.sim.episodes import load_episodes


def resolve_episodes_path(episodes: str | None, data_dir: str) -> Path:
    """The Habitat json.gz to evaluate: given, beside a given store, or `<data.dir>/test.json.gz`."""
    if not episodes:
        return Path(data_dir) / "test.json.gz"
    p = Path(episodes)
    if p.suffix == ".zarr" or p.is_dir():
        # A store's episodes live beside it: test.zarr -> test.json.gz
        return p.with_name(p.name.removesuffix(".zarr") + ".json.gz")
    return p


def collect_command(data_cfg, split: str = "test") -> str:
    """The `python -m ignav.collect` line that builds `split` of this data spec: `data=<name>`
    plus each `data.*` setting that differs from that named config (inside a Hydra app, where the
    named config can be composed; elsewhere `data.dir` is named)."""
    from omegaconf import DictConfig, OmegaConf

    node = data_cfg if isinstance(data_cfg, DictConfig) else OmegaConf.create(data_cfg)
    data = OmegaConf.to_container(node, resolve=True)  # a node resolves within its whole config
    name = data.get("name")
    cmd = f"python -m ignav.collect data={name} split={split}"
    base = None
    try:
        from hydra import compose
        from hydra.core.global_hydra import GlobalHydra

        if GlobalHydra.instance().is_initialized():
            composed = compose(config_name="collect", overrides=[f"data={name}"])
            base = OmegaConf.to_container(composed.data, resolve=True)
    except Exception:  # not a named data config, or no config to compose: name the folder
        base = None
    if base is None:
        return f"{cmd} data.dir={data.get('dir')}"
    flat, ref = _leaves(data), _leaves(base)
    extra = [f"data.{k}={v}" for k, v in flat.items() if ref.get(k, object()) != v]
    return " ".join([cmd, *extra])


def _leaves(node, prefix: str = "") -> dict:
    if isinstance(node, dict):
        out: dict = {}
        for key, value in node.items():
            out.update(_leaves(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def load_eval_episodes(
    path, num_per_category: int | None = None, seed: int = 0, sim=None, data=None
) -> list:
    """Load GridHouse episodes (IgnavError for a missing file or another simulator's episodes).
    `data`: the data spec the file belongs to, whose collect command a missing file's error names."""
    path = Path(path)
    if not path.exists():
        fix = (
            f"build it with `{collect_command(data, 'test')}`"
            if data is not None
            else "build the test split with `python -m ignav.collect split=test`"
        )
        raise IgnavError(
            f"episode file {path} does not exist; {fix} or pass episodes=<file.json.gz>"
        )
    try:
        episodes = load_episodes(path)
    except IgnavError:
        raise
    except Exception as err:  # a json.gz of another format: say which file and why
        raise IgnavError(
            f"{path} is not a GridHouse episode file ({type(err).__name__}: {err})"
        ) from None
    foreign = [e.scene_id for e in episodes if not str(e.scene_id).startswith("gridhouse/")]
    if foreign:
        raise IgnavError(
            f"{path} holds episodes of another simulator (scene_id {foreign[0]!r}); "
            "ignav evaluates GridHouse episodes (scene_id 'gridhouse/<seed>')"
        )
    if not episodes:
        raise IgnavError(f"{path} holds no episodes")
    # Each episode must fit the scene it names under these `sim` settings.
    return check_episodes(sample_per_category(episodes, num_per_category, seed), sim)


def sample_per_category(episodes: list, n: int | None, seed: int = 0) -> list:
    """A seeded random sample of up to n episodes per (path type, difficulty), in input order."""
    if n is None:
        return list(episodes)
    if n < 1:
        raise IgnavError(f"num_per_category must be >= 1 (or null for all), got {n}")
    rng = np.random.default_rng(seed)
    groups: dict[tuple[str, str], list[int]] = {}
    # Sorting by id first makes the sample independent of the file's episode order.
    order = sorted(range(len(episodes)), key=lambda i: episodes[i].episode_id)
    for i in order:
        groups.setdefault((episodes[i].path_type, episodes[i].difficulty), []).append(i)
    keep: set[int] = set()
    for key in sorted(groups):
        idx = groups[key]
        keep.update(idx if len(idx) <= n else rng.choice(idx, size=n, replace=False).tolist())
    return [e for i, e in enumerate(episodes) if i in keep]


def picture_sample(episodes: list, n: int, seed: int) -> list[str]:
    """Episode ids for videos: round-robin over categories, seeded within each category."""
    if n <= 0:
        return []
    rng = np.random.default_rng(seed)
    groups: dict[tuple[str, str], list[str]] = {}
    for e in sorted(episodes, key=lambda e: e.episode_id):
        groups.setdefault((e.path_type, e.difficulty), []).append(e.episode_id)
    queues = [list(rng.permutation(groups[k])) for k in sorted(groups)]
    picked: list[str] = []
    while len(picked) < n and any(queues):
        for q in queues:
            if q and len(picked) < n:
                picked.append(str(q.pop(0)))
    return picked
