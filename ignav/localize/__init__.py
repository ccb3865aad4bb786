"""Goal localisers: where the place a goal image shows stands, seen from the current view.

One public entry, `build_localizer(name, **overrides)`; every localiser follows `Localizer`
(`estimate(goal_rgb, rgb) -> GoalEstimate`). `geometric` is training-free (GridHouse's camera
model: wall-edge depth, distance-invariant column descriptors, a verified rigid fit). numpy,
numba and `ignav.sim` only.
"""

from __future__ import annotations

import difflib
from dataclasses import fields

from ignav.errors import IgnavError
from ignav.localize.base import Camera, GoalEstimate, Localizer, check_images
from ignav.localize.geometric import GeometricConfig, GeometricLocalizer

LOCALIZERS = ("geometric",)


def _nearest(key: str, valid) -> str:
    close = difflib.get_close_matches(key, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else f" (valid: {', '.join(sorted(valid))})"


def build_localizer(name: str, **overrides) -> Localizer:
    """The localiser `name` with its settings overridden: `camera={...}` (Camera fields) and the
    localiser's own settings (for `geometric`: `GeometricConfig` fields). IgnavError on an unknown
    name or key, naming the nearest valid one."""
    if name not in LOCALIZERS:
        raise IgnavError(f"unknown localizer {name!r}{_nearest(str(name), LOCALIZERS)}")
    camera = dict(overrides.pop("camera", None) or {})
    cam_keys = {f.name for f in fields(Camera)}
    for key in camera:
        if key not in cam_keys:
            raise IgnavError(f"unknown localizer.camera key {key!r}{_nearest(key, cam_keys)}")
    keys = {f.name for f in fields(GeometricConfig)}
    for key in overrides:
        if key not in keys:
            raise IgnavError(f"unknown localizer key {key!r}{_nearest(key, keys | {'camera'})}")
    return GeometricLocalizer(camera=Camera(**camera), config=GeometricConfig(**overrides))


def localizer_from_config(localizer_cfg, sim_cfg) -> Localizer:
    """`build_localizer` from a `localizer` config group, checked against the sim's camera."""
    settings = {str(k): v for k, v in dict(localizer_cfg).items()}
    name = settings.pop("name", None)
    if "camera" in settings:
        settings["camera"] = {str(k): v for k, v in dict(settings["camera"]).items()}
    localizer = build_localizer(name, **settings)
    localizer.camera.check_matches(
        sim_cfg.width, sim_cfg.height, sim_cfg.hfov_deg, sim_cfg.camera_height
    )
    return localizer


__all__ = [
    "LOCALIZERS",
    "Camera",
    "GeometricConfig",
    "GeometricLocalizer",
    "GoalEstimate",
    "Localizer",
    "build_localizer",
    "check_images",
    "localizer_from_config",
]
