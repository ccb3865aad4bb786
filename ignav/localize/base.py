"""What every goal localiser shares: the camera it assumes, its answer, its protocol, input checks.

A localiser looks at two images, the goal image and the current view, and says where the place
the goal image was taken stands in the current camera's frame. It never sees the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.render import check_camera
from ignav.sim.scenes import WALL_HEIGHT


@dataclass(frozen=True)
class Camera:
    """The pinhole camera a localiser assumes: image size (pixels), horizontal field of view
    (degrees) and height above the floor (metres). It must be the sim's camera."""

    width: int = 128
    height: int = 128
    hfov_deg: float = 90.0
    camera_height: float = 1.25

    def __post_init__(self) -> None:
        check_camera(self.width, self.height, self.hfov_deg, self.camera_height)

    @property
    def focal(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def wall_height(self) -> float:
        return WALL_HEIGHT

    def column_angles(self) -> np.ndarray:
        """float64 [W]: each image column's ray angle, radians, positive to the left."""
        cols = np.arange(self.width)
        return np.arctan2(self.width / 2 - 0.5 - cols, self.focal)

    def check_matches(self, width: int, height: int, hfov_deg: float, camera_height: float) -> None:
        """IgnavError when this camera is not the one described (e.g. the sim's)."""
        theirs = (int(width), int(height), float(hfov_deg), float(camera_height))
        mine = (self.width, self.height, self.hfov_deg, self.camera_height)
        if theirs != mine:
            raise IgnavError(
                f"the localiser assumes a {mine[0]}x{mine[1]} camera with hfov {mine[2]:g} deg "
                f"at {mine[3]:g} m, but the sim's is {theirs[0]}x{theirs[1]}, hfov {theirs[2]:g} "
                f"deg at {theirs[3]:g} m; set localizer.camera.* to the sim's camera"
            )


@dataclass(frozen=True)
class GoalEstimate:
    """Where the goal stands, per pair of a batch (numpy arrays [B]).

    in_view: a score in [0, 1], how much of the goal image's content this view shares;
    bearing: radians, the sign of `ignav.sim.visibility.bearing` (0 ahead, positive to the left);
    range: metres from the camera to the goal image's camera (NaN where there is no fix);
    confidence: in [0, 1], how much to trust bearing and range (0: no fix);
    heading: radians, the goal image's camera heading relative to this camera's (0: facing the same
    way, positive: turned to the left; 0 where there is no fix).
    """

    in_view: np.ndarray
    bearing: np.ndarray
    range: np.ndarray
    confidence: np.ndarray
    heading: np.ndarray

    def __len__(self) -> int:
        return len(self.in_view)

    def take(self, idx) -> GoalEstimate:
        """The rows `idx` (indices or a mask) of every field."""
        return GoalEstimate(
            **{f: np.asarray(getattr(self, f))[idx] for f in GoalEstimate.__dataclass_fields__}
        )


@runtime_checkable
class Localizer(Protocol):
    """Two images in, a `GoalEstimate` out; deterministic."""

    name: str
    camera: Camera

    def estimate(self, goal_rgb: np.ndarray, rgb: np.ndarray) -> GoalEstimate:
        """goal_rgb, rgb: uint8 [B, H, W, 3], pair b = (goal_rgb[b], rgb[b])."""
        ...


def check_images(camera: Camera, goal_rgb, rgb) -> tuple[np.ndarray, np.ndarray]:
    """The two batches as C-contiguous uint8 [B, H, W, 3] arrays, or IgnavError naming what is off."""
    out = []
    for what, images in (("goal_rgb", goal_rgb), ("rgb", rgb)):
        a = np.asarray(images)
        if a.ndim == 3:
            raise IgnavError(f"{what} must be a batch [B, H, W, 3], got one image {a.shape}")
        if a.ndim != 4 or a.shape[-1] != 3:
            raise IgnavError(f"{what} must be uint8 [B, H, W, 3], got shape {a.shape}")
        if a.dtype != np.uint8:
            raise IgnavError(f"{what} must be uint8, got {a.dtype}")
        if a.shape[1:3] != (camera.height, camera.width):
            raise IgnavError(
                f"{what} images are {a.shape[2]}x{a.shape[1]}, but the localiser's camera is "
                f"{camera.width}x{camera.height}; render at the camera's size or set "
                "localizer.camera.width/height"
            )
        out.append(np.ascontiguousarray(a))
    if len(out[0]) != len(out[1]):
        raise IgnavError(f"goal_rgb holds {len(out[0])} images but rgb holds {len(out[1])}")
    if len(out[0]) == 0:
        raise IgnavError("empty batch: estimate needs at least one (goal, view) pair")
    return out[0], out[1]
