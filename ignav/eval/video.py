"""Rollout pictures: video frames (egocentric | goal | top-down with the path so far) and path PNGs.

Videos are GIFs by default (imageio + pillow, always installed); `format: mp4` or `auto` writes MP4
when imageio-ffmpeg is installed (auto falls back to GIF without it).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ignav.errors import IgnavError
from ignav.io import atomic_file


def _resize_to_height(img: np.ndarray, height: int) -> np.ndarray:
    if img.shape[0] == height:
        return img
    from PIL import Image

    w = max(1, round(img.shape[1] * height / img.shape[0]))
    return np.asarray(Image.fromarray(img).resize((w, height), Image.NEAREST))


def compose_frame(
    panels: Sequence[np.ndarray], gap: int = 2, height: int | None = None
) -> np.ndarray:
    """Side-by-side panels (uint8 RGB) at `height` (default: the first's), with white gaps."""
    h = height or panels[0].shape[0]
    out = []
    for i, p in enumerate(panels):
        p = np.asarray(p)
        if p.ndim == 2:
            p = np.repeat(p[..., None], 3, axis=2)
        out.append(_resize_to_height(p[..., :3].astype(np.uint8), h))
        if i < len(panels) - 1:
            out.append(np.full((h, gap, 3), 255, np.uint8))
    return np.concatenate(out, axis=1)


def topdown_frame_fn(draw_topdown=None):
    """A rollout `frame_fn`: egocentric view | goal image | top-down map with the path so far."""
    if draw_topdown is None:
        from ignav.sim.topdown import draw_topdown

    def frame(env, obs) -> np.ndarray:
        ep = env.episode
        top = draw_topdown(
            env.scene,
            path=list(env.path),
            start=(*ep.start_position, ep.start_heading),
            goal=(*ep.goal_position, ep.goal_heading),
        )
        # Twice the camera resolution so the map stays legible beside the two views.
        return compose_frame([obs["rgb"], obs["goal_rgb"], top], height=2 * obs["rgb"].shape[0])

    return frame


def mp4_available() -> bool:
    """True when imageio can write MP4 (imageio-ffmpeg installed)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def video_suffix(fmt: str) -> str:
    """The file suffix for a configured format: gif, mp4, or auto (mp4 when available)."""
    if fmt not in ("gif", "mp4", "auto"):
        raise IgnavError(f"video.format must be gif, mp4 or auto, got {fmt!r}")
    if fmt == "mp4" and not mp4_available():
        raise IgnavError("video.format=mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg)")
    return ".mp4" if fmt == "mp4" or (fmt == "auto" and mp4_available()) else ".gif"


def write_video(path_stem, frames: Sequence[np.ndarray], fps: int = 8, fmt: str = "gif") -> Path:
    """Write frames as `<path_stem>.gif` or `.mp4`; returns the path written."""
    import imageio.v3 as iio

    if not frames:
        raise IgnavError("no frames to write")
    path = Path(path_stem).with_suffix(video_suffix(fmt))
    # Codecs want even sizes; pad once with white so every frame has the same shape.
    h, w = frames[0].shape[:2]
    H, W = h + h % 2, w + w % 2
    arr = np.full((len(frames), H, W, 3), 255, np.uint8)
    for i, f in enumerate(frames):
        arr[i, : f.shape[0], : f.shape[1]] = f[:H, :W, :3]
    with atomic_file(path) as tmp:
        if path.suffix == ".gif":
            # duration in ms per frame; loop=0 repeats forever
            iio.imwrite(tmp, arr, extension=".gif", duration=int(1000 / fps), loop=0)
        else:
            iio.imwrite(tmp, arr, extension=".mp4", fps=fps, codec="libx264")
    return path


def save_path_figure(
    png_path,
    agent_img: np.ndarray,
    shortest_img: np.ndarray,
    title: str,
    agent_label: str = "agent",
) -> Path:
    """Save the agent's final top-down path beside the shortest path as one PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    h, w = agent_img.shape[:2]
    fig, axes = plt.subplots(1, 2, figsize=(8, 4.0 * h / w + 0.7))  # tight around the maps
    for ax, img, name in zip(axes, (agent_img, shortest_img), (agent_label, "shortest path")):
        ax.imshow(img)
        ax.set_title(name, fontsize=10)
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(png_path)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    return path
