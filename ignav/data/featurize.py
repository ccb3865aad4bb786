"""Caching frozen-encoder features for every frame and goal of a store (`python -m ignav.features`'s
library: `build_features`, and `feature_stores`, the stores a feature job covers).

Features land in `<store>/features/<encoder.key>/` as float16, written one chunk-aligned block at a
time with a progress attribute after each, so an interrupted run resumes where it stopped; the
complete marker is set last. A group written by a different encoder under the same key is refused.
A background thread reads and decodes the next batches of images while the encoder runs on this one
(one pipeline over frames and goals, in pieces of a few batches, so a small store pays no fixed wait),
and a second one writes each finished chunk while the next is encoded.

A goal-fused encoder (`encoder.goal_fused`) encodes each frame together with its own episode's goal
image (frames/episode_index) and each goal with itself, the pairs the policy sees in training and in
rollouts; its key says so. Each goal image is preprocessed once per read piece, not once per frame.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from ignav.data.features_cache import FEATURES_CHUNK, FeatureWriter
from ignav.data.store import FRAMES_CHUNK, TrajectoryStore, store_paths
from ignav.errors import IgnavError
from ignav.task import SPLITS

log = logging.getLogger(__name__)


def _prefetch(read, blocks: list[tuple], depth: int = 2) -> Iterator[tuple[tuple, Any]]:
    """Yield (block, read(*block)) for each block, reading ahead in a background thread."""
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop_flag = threading.Event()

    def worker() -> None:
        try:
            for block in blocks:
                if stop_flag.is_set():
                    return
                q.put((block, read(*block)))
            q.put(None)
        except BaseException as err:  # surface reader errors in the consumer thread
            q.put(err)

    thread = threading.Thread(target=worker, daemon=True)
    thread.start()
    try:
        while (item := q.get()) is not None:
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop_flag.set()
        while thread.is_alive():  # drain so a blocked put() can finish
            with contextlib.suppress(queue.Empty):
                q.get(timeout=0.1)


def _encode(
    encoder,
    images: np.ndarray,
    batch_size: int,
    goals: np.ndarray | None = None,
    goal_index: np.ndarray | None = None,
) -> np.ndarray:
    """Encode uint8 images [n,H,W,3] in batches -> float16 [n, dim].

    A goal-fused encoder pairs image i with goal image goals[goal_index[i]] (goals [G,H,W,3]; None:
    each image is its own goal). Each goal image is preprocessed once here, not once per frame: the
    same pairs, about a third less work for a 128 px store and a 64 px encoder."""
    out = np.empty((len(images), encoder.dim), dtype=np.float16)
    if not getattr(encoder, "goal_fused", False):
        for i in range(0, len(images), batch_size):
            batch = torch.from_numpy(np.ascontiguousarray(images[i : i + batch_size]))
            out[i : i + len(batch)] = encoder(batch).cpu().numpy()
        return out
    with torch.no_grad():
        if goals is not None:
            used, local = np.unique(goal_index, return_inverse=True)
            prepared = encoder.preprocess(torch.from_numpy(goals[used]))  # [U,S,S,3]
        for i in range(0, len(images), batch_size):
            x = encoder.preprocess(
                torch.from_numpy(np.ascontiguousarray(images[i : i + batch_size]))
            )
            pair = x if goals is None else prepared[torch.from_numpy(local[i : i + len(x)])]
            out[i : i + len(x)] = encoder.fuse(x, pair).cpu().numpy()
    return out


def _frames_reader(store: TrajectoryStore, fused: bool):
    """read(lo, hi) -> (frames [lo, hi), goals, goal_index): for a goal-fused encoder, goal images
    [G,H,W,3] and each frame's row in them (its episode's goal); otherwise (frames, None, None).

    Consecutive pieces mostly share their episodes, so the goal images are read as whole goal
    chunks and kept until a piece needs goals outside them, and the frames' episode ids a feature
    chunk at a time: each is read once, not once per piece."""
    if not fused:
        return lambda lo, hi: (store.read_frames("rgb", lo, hi), None, None)
    kept = {"lo": 0, "hi": 0, "rows": None}  # goal images of episodes [lo, hi)

    def goals_of(episode: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = int(episode.min()), int(episode.max()) + 1
        if not (kept["lo"] <= lo and hi <= kept["hi"]):
            lo -= lo % FRAMES_CHUNK  # goal images are chunked as frame images are
            hi = min(hi + (-hi) % FRAMES_CHUNK, store.num_episodes)
            if kept["lo"] <= lo < kept["hi"]:  # the pieces move forward: read only new chunks
                new = store.read_goals("rgb", slice(kept["hi"], hi))
                rows = np.concatenate([kept["rows"][lo - kept["lo"] :], new])
            else:
                rows = store.read_goals("rgb", slice(lo, hi))
            kept.update(lo=lo, hi=hi, rows=rows)
        return kept["rows"], episode - kept["lo"]

    block = {"lo": 0, "hi": 0, "rows": None}  # episode_index of one feature chunk's frames

    def episodes_of(lo: int, hi: int) -> np.ndarray:
        # Pieces never straddle a feature chunk (`_pieces`): one read serves all of a chunk's
        # pieces, where a read per piece cost a fixed zarr call each.
        if not (block["lo"] <= lo and hi <= block["hi"]):
            b_lo = lo - lo % FEATURES_CHUNK
            b_hi = min(max(b_lo + FEATURES_CHUNK, hi), store.num_frames)
            block.update(lo=b_lo, hi=b_hi, rows=store.read_frames("episode_index", b_lo, b_hi))
        return block["rows"][lo - block["lo"] : hi - block["lo"]]

    def read(lo: int, hi: int):
        return store.read_frames("rgb", lo, hi), *goals_of(episodes_of(lo, hi))

    return read


# Rows per read piece: each store read is a zarr call with a fixed cost (reads alone: 7.0k images/s
# in 64-row pieces, 9.9k in 256-row ones, on a study store, one thread), a goal image is
# preprocessed once per piece, and the encoder still waits only for the first ~12 MB piece.
READ_ROWS = 256


def _pieces(name: str, start: int, rows: int, size: int) -> list[tuple[str, int, int]]:
    """(name, lo, hi) read pieces of `size` rows, from the resume point, that never straddle a
    feature chunk: every zarr chunk is then written exactly once, when its last piece is encoded."""
    pieces = []
    for block in range(start, rows, FEATURES_CHUNK):
        end = min(block + FEATURES_CHUNK, rows)
        pieces += [(name, lo, min(lo + size, end)) for lo in range(block, end, size)]
    return pieces


def read_size(batch_size: int) -> int:
    """Rows per read piece for an encoder batch size (a whole number of batches)."""
    return max(batch_size, READ_ROWS // batch_size * batch_size)


def _build_one(path: Path, encoder, batch_size: int, progress: bool) -> None:
    store = TrajectoryStore.open(path)
    writer = FeatureWriter(path, encoder.key, encoder.dim, encoder.fingerprint)
    if writer.complete:
        log.info("features %s already complete in %s", encoder.key, path)
        return
    fused = bool(getattr(encoder, "goal_fused", False))
    readers = {
        "frames": _frames_reader(store, fused),
        "goals": lambda lo, hi: (store.read_goals("rgb", slice(lo, hi)), None, None),
    }
    rows = {"frames": writer.num_frames, "goals": writer.num_goals}
    # One read-ahead pipeline of pieces over frames then goals: the encoder waits only for the
    # first piece, not for a whole chunk of each array (the fixed cost of a small store).
    pieces = [
        piece
        for name in ("frames", "goals")
        for piece in _pieces(name, writer.done(name), rows[name], read_size(batch_size))
    ]
    try:
        _encode_pieces(path, encoder, batch_size, progress, writer, readers, pieces, rows)
    except IgnavError as err:  # a corrupt store: keep nothing this run began, or say what is kept
        if writer.created:
            writer.discard()
            raise
        kept = path / "features" / encoder.key
        raise IgnavError(
            f"{err}; the partial features {encoder.key} written before stay in {kept} so a rerun "
            f"resumes them (delete that folder to drop them)"
        ) from None
    writer.finalize()


def _encode_pieces(path, encoder, batch_size, progress, writer, readers, pieces, rows) -> None:
    """Encode `pieces` (read ahead) and write each finished chunk behind, in order."""
    total = rows["frames"] + rows["goals"]
    done = writer.done("frames") + writer.done("goals")
    pending: dict[str, list[np.ndarray]] = {"frames": [], "goals": []}
    # Write-behind: a finished chunk is written (data, then its progress marker) in a second thread
    # while the next one is encoded; one write at a time, in order, so a crash still re-does at
    # most the chunk in flight, and a write error surfaces at the next chunk.
    in_flight: Future | None = None
    with (
        ThreadPoolExecutor(max_workers=1) as write_behind,
        tqdm(
            total=total,
            initial=done,
            unit="img",
            desc=f"features {path.name}",
            disable=not progress,
        ) as bar,
    ):

        def read(name: str, lo: int, hi: int):
            return readers[name](lo, hi)

        for (name, _, hi), (images, goals, goal_index) in _prefetch(read, pieces, depth=4):
            pending[name].append(_encode(encoder, images, batch_size, goals, goal_index))
            if hi % FEATURES_CHUNK == 0 or hi == rows[name]:  # the chunk is complete
                block = np.concatenate(pending[name])
                pending[name] = []
                if in_flight is not None:
                    in_flight.result()  # so writer.done() below counts every earlier chunk
                in_flight = write_behind.submit(writer.write, name, writer.done(name), block)
            bar.update(len(images))
        if in_flight is not None:
            in_flight.result()


def build_features(
    store_path: str | Path, encoder, batch_size: int = 64, progress: bool = True
) -> str:
    """Cache `encoder` features for a store (or each shard of a folder); returns the feature key.

    `encoder`: a frozen encoder (`ignav.models.encoder.FrozenEncoder`: its `key`, `dim` and
    `fingerprint`, called on a batch; a goal-fused one's `preprocess` and `fuse`)."""
    encoder.eval()
    for path in store_paths(store_path):
        _build_one(path, encoder, batch_size, progress)
    return encoder.key


def resolve_device(device: str) -> torch.device:
    """`auto` -> cuda when available, else cpu; any other name as given."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def feature_stores(cfg) -> list[Path]:
    """The stores a feature job covers (`store`, else `split`'s, `all`: every split's under
    `data.dir`), each opened and checked before anything is encoded."""
    splits = SPLITS if cfg.split == "all" else (cfg.split,)
    if any(s not in SPLITS for s in splits):
        raise IgnavError(f"split={cfg.split!r}; choose one of {[*SPLITS, 'all']}")
    stores = (
        [Path(cfg.store)]
        if cfg.get("store")
        else [Path(cfg.data.dir) / f"{s}.zarr" for s in splits]
    )
    for path in stores:  # validate everything before spending time on encoding
        TrajectoryStore.open(path, image_size=cfg.data.image_size)
    return stores
