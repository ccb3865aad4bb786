"""The navigation measures, defined once: Success, SPL, SoftSPL (Habitat's) and NRNS success.

With l the geodesic start-goal distance, p the length of the path walked, d_T the final geodesic
distance to the goal and S the success flag:

    Success = 1 if the agent called STOP with d_T < success_distance, else 0
    SPL     = S * l / max(l, p)
    SoftSPL = max(0, 1 - d_T / l) * l / max(l, p)          (needs no STOP)
    NRNS success = 1 if the final euclidean distance to the goal <= radius, else 0 (needs no STOP)

The degenerate case l = 0 (an episode that starts at the goal) is defined here and nowhere else:
the efficiency term l / max(l, p) is 1 when l = p = 0 (the agent never moved, so the walked path
equals the shortest one) and 0 when p > 0 (0 / p); SoftSPL's progress term is 1 if d_T = 0 and 0
otherwise. The env reports these per step in its `info`, and rollouts read them from there.

Every function takes plain numbers (and returns a float) or numpy arrays (and returns an array).
Scalars take a plain-float path, because the env calls these on every step.
"""

from __future__ import annotations

import numpy as np


def _scalar_eff(geodesic: float, path_length: float) -> float:
    denom = max(geodesic, path_length)
    return geodesic / denom if denom > 0 else 1.0


def _scalar_progress(final_distance: float, geodesic: float) -> float:
    if geodesic > 0:
        return max(0.0, 1.0 - final_distance / geodesic)
    return 1.0 if final_distance <= 0 else 0.0


_SCALARS = (int, float, bool, np.number, np.bool_)


def _all_scalar(*values) -> bool:
    # isinstance first: np.ndim costs microseconds, and the env calls this every step.
    return all(isinstance(v, _SCALARS) or np.ndim(v) == 0 for v in values)


def success(called_stop, distance_to_goal, success_distance: float = 1.0):
    """1.0 where STOP was called with geodesic distance to the goal < success_distance, else 0.0."""
    if _all_scalar(called_stop, distance_to_goal):
        return float(bool(called_stop) and float(distance_to_goal) < success_distance)
    hit = np.asarray(called_stop, dtype=bool) & (np.asarray(distance_to_goal) < success_distance)
    return hit.astype(np.float64)


def spl(success, geodesic, path_length):
    """Success weighted by path length: S * l / max(l, p) (float for scalars, array otherwise)."""
    if _all_scalar(success, geodesic, path_length):
        return float(success) * _scalar_eff(float(geodesic), float(path_length))
    return np.vectorize(
        lambda s, g, p: float(s) * _scalar_eff(float(g), float(p)), otypes=[np.float64]
    )(success, geodesic, path_length)


def soft_spl(final_distance, geodesic, path_length):
    """SoftSPL: max(0, 1 - d_T / l) * l / max(l, p) (float for scalars, array otherwise)."""

    def one(d, g, p):
        return _scalar_progress(float(d), float(g)) * _scalar_eff(float(g), float(p))

    if _all_scalar(final_distance, geodesic, path_length):
        return one(final_distance, geodesic, path_length)
    return np.vectorize(one, otypes=[np.float64])(final_distance, geodesic, path_length)


def nrns_success(final_euclidean, radius: float = 1.0):
    """NRNS convention: 1.0 where the final euclidean distance to the goal is <= radius (no STOP)."""
    if _all_scalar(final_euclidean):
        return float(float(final_euclidean) <= radius)
    return (np.asarray(final_euclidean) <= radius).astype(np.float64)
