"""Where the feature job's time goes on the features bench's store (issue 10's ratio).

    python experiments/encoders/features_profile.py

Collects the bench's quickstart-size store (8 val scenes), then prints: the job's wall time three
times; one-call and per-piece (64 rows) reads of the frames; a cProfile of one job (the encoder's
preprocess and resize lines are the ones to read); and the time of reading the frames in 64-row
pieces from copies of the frames array under other codecs (zstd as the store writes, zstd level 1,
blosc-lz4 with and without bit shuffle, blosc-zstd, none), with their size on disk.
"""

import cProfile
import pstats
import shutil
import tempfile
import time
from pathlib import Path

import zarr
from zarr.codecs import BloscCodec, ZstdCodec

from ignav.bench import features as bench
from ignav.data.featurize import build_features
from ignav.data.store import TrajectoryStore
from ignav.models.encoder import build_encoder

CODECS = {
    "zstd0": ZstdCodec(level=0),
    "zstd1": ZstdCodec(level=1),
    "lz4": BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"),
    "lz4-bitshuffle": BloscCodec(cname="lz4", clevel=5, shuffle="bitshuffle"),
    "blosc-zstd1": BloscCodec(cname="zstd", clevel=1, shuffle="noshuffle"),
    "none": None,
}


def _mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


def _pieces_s(array, rows: int) -> float:
    """Fastest of 3 passes reading `array` in 64-row pieces."""
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for lo in range(0, rows, 64):
            array[lo : min(lo + 64, rows)]
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="ignav-features-profile-"))
    try:
        store_path = bench.collect_bench_store(tmp, scenes=8, quota=2)
        encoder = build_encoder(bench.compose_features(tmp).encoder).eval()
        for _ in range(3):
            print(f"job {bench.time_feature_job(encoder, store_path)[0]:.3f} s")
        store = TrajectoryStore.open(store_path)
        n = store.num_frames
        t = time.perf_counter()
        frames = store.read_frames("rgb", 0, n)
        print(f"frames in one read {time.perf_counter() - t:.3f} s, {frames.shape}")
        rgb = zarr.open_group(str(store_path))["frames/rgb"]
        print(f"frames in 64-row pieces {_pieces_s(rgb, n):.3f} s")
        shutil.rmtree(store_path / "features", ignore_errors=True)
        profile = cProfile.Profile()
        profile.enable()
        build_features(store_path, encoder, 64, progress=False)
        profile.disable()
        pstats.Stats(profile).sort_stats("cumulative").print_stats(25)
        for name, codec in CODECS.items():
            path = tmp / f"{name}.zarr"
            copy = zarr.create_array(
                str(path), shape=frames.shape, dtype=frames.dtype, chunks=rgb.chunks,
                compressors=codec,
            )  # fmt: skip
            copy[:] = frames
            reads = _pieces_s(zarr.open_array(str(path)), n)
            print(f"{name:15s} {_mb(path):7.1f} MB on disk, 64-row pieces {reads:.3f} s")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
