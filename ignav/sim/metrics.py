"""Habitat's navigation measures on plain numbers or numpy arrays (the env and eval/ both use these).

SPL = S * l / max(l, p) and SoftSPL = max(0, 1 - d_T / l) * l / max(l, p), with l the geodesic
start-goal distance, p the path walked and d_T the final geodesic distance to the goal. For l = 0
(a degenerate episode that starts at the goal) the efficiency term is taken as 1 rather than 0/0,
and SoftSPL's progress term is 1 if d_T = 0 and 0 otherwise. Scalars take a plain-float path,
because the env calls these on every step.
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
