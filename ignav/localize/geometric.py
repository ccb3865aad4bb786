"""`localizer=geometric`: where the goal stands, from the two images and GridHouse's camera model alone.

Training-free. Every step recovers structure the renderer's model fixes, column by column:

1. **Depth per column from the wall's top edge.** Walls are all `WALL_HEIGHT` tall and the camera's
   height and focal length are known, so the row where the ceiling ends gives the wall's
   perpendicular distance. The ceiling is found by its shading: a ceiling pixel is its room's colour
   times the renderer's fog factor of that row's distance, so down a column the ceiling's colour,
   divided by that factor, stays inside one interval (per room); the first row that leaves it and
   does not start another ceiling run is the wall's top edge. A column whose top row is already wall
   (a wall nearer than about 1.3 m) gets no depth (`texture_depth=true`: one from where its
   texture's colour changes at known heights; off by default, chosen on val pairs).
   **A goal image facing a near wall** (`near_wall=true`, the default), with fewer than
   `near_wall_columns` columns with a depth, gets one for the others from the wall's plane,
   paired with each view: the row below the horizon sees the wall at camera height at any
   distance, so the view's colour there, fog removed with its depth, against the goal's gives each
   goal column the depths the fog allows (`fog_depth_bins`); the planes (distance, normal angle;
   up to two, a corner) that most goal columns agree with give them a depth (`near_wall_depth`),
   and both images are described in bands of height a wall 0.15 m away still shows
   (`NEAR_BANDS`) for the usual fit. Its `goal_columns` statistic stays the image's own count;
   its confidence is scaled by `near_wall_confidence`.
2. **A distance-invariant descriptor per column**: the wall's colour in four bands of world height
   (0.95-2.45 m, above any furniture), fog removed with the depth of step 1.
3. **Correspondences**: each goal column's few nearest view columns by descriptor.
4. **A rigid fit**: each correspondence, with the wall's direction at both columns (from a line
   fitted to the inverse depth of up to 8 columns either side: a row-quantised depth is a
   staircase), proposes one 2-D rigid motion; every proposal is
   verified densely (each goal column moved into the view, projected, and checked against the
   view's depth and descriptor there: agreement, occlusion or see-through contradiction; with
   `preview_step`, first on every few columns, and in full only the preview's best); the best
   is refined by a least-squares fit to its inliers, then verified again.
5. **Scores**: `in_view` is a logistic model of "shares the goal view" over the fit's verified
   columns, contradictions, score (its floor term apart, where it agrees), the goal image's
   columns with a depth, how close the best different motion came, and how far off the view's
   axis the fitted goal lies (`in_view_features`; nine weights in `GeometricConfig`, fitted on
   training-scene pairs, whose labels are free, by `python -m ignav.analysis.localize_weights`);
   `confidence` discounts the verified columns by
   contradictions and by how close the best different motion came (a repeated texture gives two
   good fits).

The goal stands at the goal camera's origin, moved into the view's frame: its bearing and range
follow. All kernels are numba, one pair at a time, deterministic (no random sampling).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numba
import numpy as np

from ignav.errors import IgnavError
from ignav.localize.base import Camera, GoalEstimate, check_images
from ignav.sim.render import CEILING_SHADE, FOG
from ignav.sim.scenes import CEILING_COLOURS

BANDS = ((0.95, 1.25), (1.25, 1.6), (1.6, 2.0), (2.0, 2.45))  # world heights of the descriptor (m)
# What the logistic in-view score reads of a fit (`in_view_features`).
IN_VIEW_FEATURES = ("inliers", "contradictions", "wall_score", "floor_agreement", "goal_columns",
                    "ambiguity", "log_inliers", "abs_bearing")  # fmt: skip


@dataclass(frozen=True)
class FitConfig:
    """Settings of the correspondence, rigid fit and scores that every column localiser shares
    (`GeometricConfig` and `ignav.localize.learned.LearnedConfig` add their own; defaults chosen on
    val-split pairs).

    candidates: view columns kept per goal column as correspondences.
    match_max: largest descriptor distance (mean abs. difference) of a correspondence.
    verify_max: largest descriptor distance at which a verified column agrees in appearance.
    depth_tol: relative depth agreement in verification (plus 0.1 m).
    contradiction_weight: what one see-through contradiction costs against one agreement.
    refine_iters: least-squares refinements of the best motion.
    refine_slack: a refinement is kept while it lowers the motion's score by at most this share.
    min_inliers: fewer verified columns than this give no fix.
    features_full: verified rare columns at which the confidence's structure term reaches 1.
    support_full: verified columns at which the confidence's support term reaches 1.
    floor_weight: weight of the floor check (goal floor samples carried into the view) in a
        motion's score.
    rare_max: a goal column looks rare when at most this share of the goal image's columns look
        like it; verified rare columns make the confidence.
    rare_weight: extra score of a motion per agreement at a rare column.
    proposal_stride: proposals come from every this-many-th goal column (1: all; fewer is faster).
    preview_step: each proposal is first verified on every this-many-th column of both images
        and floor sample (1: no preview, every proposal verified in full).
    preview_keep: with a preview, the proposals verified in full: the best this many of it.
    score_full: the motion's score at which the confidence's support term reaches 1 (0: the
        support term counts agreements instead, up to `support_full`).
    explained_power: the confidence is multiplied by the share of the goal columns the motion
        puts in view that agree, to this power (0: not).
    in_view_power: the confidence is multiplied by the in-view score to this power (0: not).
    in_view_weights: logistic weights of the in-view score over `in_view_features` (intercept
        first; `fit_in_view_weights` fits them); empty: the verified share of the goal's columns.
    """

    candidates: int = 3
    match_max: float = 0.06
    verify_max: float = 0.04
    depth_tol: float = 0.08
    contradiction_weight: float = 1.0
    refine_iters: int = 3
    refine_slack: float = 0.1
    min_inliers: int = 6
    features_full: int = 16
    support_full: int = 64
    floor_weight: float = 1.0
    rare_max: float = 0.2
    rare_weight: float = 1.0
    proposal_stride: int = 1
    preview_step: int = 1
    preview_keep: int = 16
    score_full: float = 0.0
    explained_power: float = 0.0
    in_view_power: float = 0.0
    in_view_weights: tuple = ()

    def __post_init__(self) -> None:
        # key: (integer?, lowest, highest, whether the lowest is allowed)
        bounds = {
            "candidates": (True, 1, 16, True),
            "match_max": (False, 0.0, 1.0, False),
            "verify_max": (False, 0.0, 1.0, False),
            "depth_tol": (False, 0.0, 1.0, False),
            "contradiction_weight": (False, 0.0, math.inf, True),
            "refine_iters": (True, 0, 10, True),
            "refine_slack": (False, 0.0, 1.0, True),
            "min_inliers": (True, 2, math.inf, True),
            "features_full": (True, 1, math.inf, True),
            "support_full": (True, 1, math.inf, True),
            "floor_weight": (False, 0.0, math.inf, True),
            "rare_max": (False, 0.0, 1.0, True),
            "rare_weight": (False, 0.0, math.inf, True),
            "proposal_stride": (True, 1, math.inf, True),
            "preview_step": (True, 1, 16, True),
            "preview_keep": (True, 1, math.inf, True),
            "score_full": (False, 0.0, math.inf, True),
            "explained_power": (False, 0.0, math.inf, True),
            "in_view_power": (False, 0.0, math.inf, True),
        }
        for key, (whole, lo, hi, lo_ok) in bounds.items():
            v = getattr(self, key)
            kind = (int,) if whole else (int, float)
            number = isinstance(v, kind) and not isinstance(v, bool)
            if not (number and (v >= lo if lo_ok else v > lo) and v <= hi):
                what = "an integer" if whole else "a number"
                if hi == math.inf:
                    span = f"{'>=' if lo_ok else '>'} {lo:g}"
                else:
                    span = f"in {'[' if lo_ok else '('}{lo:g}, {hi:g}]"
                raise IgnavError(f"localizer.{key} must be {what} {span}, got {v!r}")
        w = self.in_view_weights
        ok = isinstance(w, Sequence) and not isinstance(w, str)
        ok = ok and len(w) in (0, len(IN_VIEW_FEATURES) + 1)
        if not (ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in w)):
            raise IgnavError(
                f"localizer.in_view_weights must be empty or {len(IN_VIEW_FEATURES) + 1} numbers "
                f"(intercept, then {', '.join(IN_VIEW_FEATURES)}), got {w!r}"
            )
        object.__setattr__(self, "in_view_weights", tuple(float(x) for x in w))


@dataclass(frozen=True)
class GeometricConfig(FitConfig):
    """Settings of the geometric localiser: `FitConfig`'s, plus

    texture_depth: depth of near walls (top edge out of view) from their texture's known heights
        (off: on val pairs those columns cost more in-view AUC (0.853 -> 0.818 with the in-view
        weights refitted) and bearing (72% -> 68% within 10 deg) than they give).
    shade_free_score, shade_free_confidence: the rare columns that the motion's score rewards
        (`rare_weight`) and those the confidence counts (`rare_inliers`) are found shade-free
        (`rare_codes`: the renderer's two wall faces, 1.0 and 0.8 bright, are one kind) instead
        of by colour. Off (sixth round): the score's gave more answers within 10 deg on val
        and held-out train scenes (+0.9 and +1.7 points), none more on test, and 0.7-3 points
        less Success in val rollouts; the confidence's covers half as much.
    near_wall: a goal image with fewer than `near_wall_columns` columns with a depth (a wall
        nearer than about 1.27 m fills the others) is fitted on a depth from the near wall's
        planes, which the fog checks against the view (`near_wall_depth`; on by default: on the
        val pairs sharing the goal view, within 10 deg 72% -> 84%, in-view AUC 0.874 -> 0.909
        with the weights refitted); its `goal_columns` statistic stays the image's own count.
    near_wall_planes: at most this many planes (2: a corner).
    near_wall_columns: the goal images with fewer columns with a depth than this take the
        near-wall path (90, chosen on val over 6 / 60 / 90 / 110; its columns with a depth keep
        theirs, the path's two bands describe the whole pair).
    near_wall_confidence: the confidence of a near-wall fit is multiplied by this (0.5, chosen on
        val over 0 / 0.5 / 1: a plain near wall fits views that share nothing too).
    tangent_window: half-width of the line fitted to the inverse depth for each column's wall
        direction (0: from the neighbours two columns away; see `column_geometry`).
    proposal_stride: as `FitConfig`'s, 2 here: the fitted wall directions give about a third
        more columns a direction, so every second one proposes (as many proposals as before).
    contradiction_weight, rare_weight: as `FitConfig`'s, 4 and 3 here (chosen on val pairs once
        the wall directions were fitted): in a room whose plain walls all look alike, a wrong
        motion that lays more wall over wall collects more agreements than the true one, and only
        its contradictions and the rare columns tell them apart.
    in_view_weights: as `FitConfig`'s; here the logistic model (the share of verified columns
        alone ranks shared content worse: it ignores how many columns the goal image could give).
    score_full, explained_power: as `FitConfig`'s, 0 (off) by default. The third round's
        confidence (256: two agreements for each of the 128 columns, and 3, with
        `in_view_power=1`; chosen on val pairs) cut the confident answers' false alarms on
        held-out train-scene pairs from 3.1% to 0.9%, but the goal tracker, its consumer, did not
        gain in rollouts chosen on val (experiments/localize/README.md, "Third round").
    in_view_power: as `FitConfig`'s, 2 here (fifth round, with the near-wall fits and the in-view
        score of AUC 0.9: on val the confident answers cover 30.6% of the sharing pairs at 100%
        right against 27.8% at 96.7%, false alarms 0.6% both; on train scenes 40-69 false alarms
        3.2% -> 1.1%). It lowers the confidence's scale: the tracker's gate
        (`eval.tracking.min_confidence`) went from 0.2 to 0.1 with it, chosen on val rollouts.
    """

    texture_depth: bool = False
    shade_free_score: bool = False
    shade_free_confidence: bool = False
    near_wall: bool = True
    near_wall_planes: int = 2
    near_wall_columns: int = 90
    near_wall_confidence: float = 0.5
    tangent_window: int = 8
    proposal_stride: int = 2
    contradiction_weight: float = 4.0
    rare_weight: float = 3.0
    # fitted on 2,880 train-scene pairs by `python -m ignav.analysis.localize_weights` (a test
    # checks it)
    in_view_weights: tuple = (
        -3.1583, -2.8533, -1.8638, 1.7916, 1.5705, -1.2339, -0.2030, 1.0844, -0.4396,
    )  # fmt: skip
    score_full: float = 0.0
    explained_power: float = 0.0
    in_view_power: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        v = self.tangent_window
        if not (isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 32):
            raise IgnavError(f"localizer.tangent_window must be an integer in [0, 32], got {v!r}")
        for key in ("shade_free_score", "shade_free_confidence"):
            if not isinstance(getattr(self, key), bool):
                raise IgnavError(
                    f"localizer.{key} must be true or false, got {getattr(self, key)!r}"
                )
        if not isinstance(self.near_wall, bool):
            raise IgnavError(f"localizer.near_wall must be true or false, got {self.near_wall!r}")
        v = self.near_wall_planes
        if not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 4):
            raise IgnavError(f"localizer.near_wall_planes must be an integer in [1, 4], got {v!r}")
        v = self.near_wall_columns
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
            raise IgnavError(f"localizer.near_wall_columns must be an integer >= 1, got {v!r}")
        v = self.near_wall_confidence
        if not (isinstance(v, int | float) and not isinstance(v, bool) and 0.0 <= v <= 1.0):
            raise IgnavError(
                f"localizer.near_wall_confidence must be a number in [0, 1], got {v!r}"
            )


# ---------------------------------------------------------------------------------------------
# Step 1-2: per-column depth, points, wall directions and descriptors of one image.


def ceiling_shades(camera: Camera) -> np.ndarray:
    """float64 [H]: the renderer's ceiling brightness factor of each row above the horizon (0 below)."""
    rows = np.arange(camera.height) + 0.5 - 0.5 * camera.height
    with np.errstate(divide="ignore"):
        t = np.where(
            rows < 0, -(camera.wall_height - camera.camera_height) * camera.focal / rows, np.inf
        )
    return np.where(rows < 0, CEILING_SHADE / (1.0 + FOG * t), 0.0)


@numba.njit(cache=True)
def _interval_ok(img, r, c, s, lo, hi, slack):
    """Intersect the ceiling-colour interval [lo, hi] with row r's; False (unchanged) if empty."""
    nlo = np.empty(3)
    nhi = np.empty(3)
    for k in range(3):
        v = img[r, c, k]
        nlo[k] = max(lo[k], v / s[r] - slack)
        nhi[k] = min(hi[k], (v + 1.0) / s[r] + slack)
        if nlo[k] > nhi[k]:
            return False
    for k in range(3):
        lo[k] = nlo[k]
        hi[k] = nhi[k]
    return True


@numba.njit(cache=True)
def _in_ceiling_range(lo, hi, c_lo, c_hi):
    ok = True
    for k in range(3):
        ok = ok and c_lo <= hi[k] and lo[k] <= c_hi
    return ok


@numba.njit(cache=True)
def _edge_row(img, c, s, n_up, c_lo, c_hi, confirm, slack):
    """First wall row of column c (0: the top row is already wall; n_up: no wall above the horizon)."""
    lo = np.full(3, -1e9)
    hi = np.full(3, 1e9)
    _interval_ok(img, 0, c, s, lo, hi, slack)
    r = 1
    while r < n_up:
        if _interval_ok(img, r, c, s, lo, hi, slack):
            r += 1
            continue
        # Row r leaves the run: another room's ceiling (a run of `confirm` rows in ceiling range)?
        if r + confirm <= n_up:
            lo2 = np.full(3, -1e9)
            hi2 = np.full(3, 1e9)
            ok = True
            for q in range(r, r + confirm):
                if not _interval_ok(img, q, c, s, lo2, hi2, slack):
                    ok = False
                    break
            if ok and _in_ceiling_range(lo2, hi2, c_lo, c_hi):
                lo[:] = lo2
                hi[:] = hi2
                r += confirm
                continue
        break
    return r


# Where the wall's top edge is out of view (a wall nearer than about 1.3 m), the texture's vertical
# pattern still fixes the distance: its colour changes at known heights. (spacing, first offset,
# second offset or NaN, fewest changes to accept): horizontal bands every 0.1 m, a large checker
# every 0.5 m, bricks' mortar lines (0.025 m thick) every 0.25 m, a wainscot's rail at 0.92 m.
TEXTURE_LATTICES = np.array(
    [[0.1, 0.0, np.nan, 3], [0.5, 0.0, np.nan, 2], [0.25, 0.0, 0.025, 3], [100.0, 0.92, np.nan, 1]]
)


@numba.njit(cache=True)
def _texture_depth(img, c, focal, cam_h, lattices):
    """Perpendicular depth of a near wall in column c from where its colour changes, or NaN."""
    H = img.shape[0]
    hz = 0.5 * H
    rows = np.empty(H, np.int64)
    n = 0
    for r in range(1, H):
        d = 0
        for ch in range(3):
            d = max(d, abs(int(img[r, c, ch]) - int(img[r - 1, c, ch])))
        if d > 8:
            rows[n] = r
            n += 1
    if n == 0 or n > 40:
        return np.nan
    best_t = np.nan
    best_score = 0.5
    for m in range(lattices.shape[0]):
        sp, o1, o2, need = lattices[m, 0], lattices[m, 1], lattices[m, 2], lattices[m, 3]
        for ti in range(116):
            t = 0.2 + 0.01 * ti
            q = t / focal  # metres per row on the wall
            z_top = cam_h + hz * q
            z_bot = cam_h - hz * q
            hit = 0
            for i in range(n):
                z = cam_h - (rows[i] - hz) * q  # height of the boundary above row rows[i]
                for o in (o1, o2):
                    if o != o:
                        continue
                    k = math.floor((z - o) / sp + 0.5)
                    if abs(z - (k * sp + o)) / q < 0.75:
                        hit += 1
                        break
            if hit < need:
                continue
            # the pattern's changes that should show in this column's height range
            pred = 0
            for o in (o1, o2):
                if o != o:
                    continue
                k0 = math.ceil((z_bot - o) / sp)
                k1 = math.floor((z_top - o) / sp)
                if k1 >= k0:
                    pred += k1 - k0 + 1
            score = hit - 0.5 * (pred - hit) - 0.5 * (n - hit)
            if score > best_score:
                best_score = score
                best_t = t
    return best_t


@numba.njit(cache=True)
def column_geometry(depth, focal, window=0, quantum=0.0):
    """Per column of a depth row [W] (NaN: none): the back-projected point (forward, left) [W, 2]
    and the unit wall direction [W, 2] (NaN where the wall bends: a corner or a depth jump).

    window 0: the direction from the neighbours two columns away, where depth is smooth.
    window k > 0: from a straight line fitted to the inverse depth (affine in the column on a
    plane) over the columns c-k..c+k, halving k down to 2 until every column lies within
    `quantum` (plus 0.2%) of the line: depth from a pixel row is a staircase, whose flat steps
    look like a wall facing the camera to the two-column rule."""
    W = depth.shape[0]
    pts = np.full((W, 2), np.nan)
    for c in range(W):
        if depth[c] == depth[c]:
            pts[c, 0] = depth[c]
            pts[c, 1] = depth[c] * (0.5 * W - 0.5 - c) / focal
    tang = np.full((W, 2), np.nan)
    if window > 0:
        for c in range(W):
            if depth[c] != depth[c]:
                continue
            k = window
            while k >= 2:
                lo, hi = c - k, c + k
                ok = lo >= 0 and hi < W
                if ok:
                    for q in range(lo, hi + 1):
                        if depth[q] != depth[q]:
                            ok = False
                            break
                if ok:
                    # least squares i(q) = a + b (q - c); the columns are symmetric about c
                    sa = 0.0
                    sb = 0.0
                    sxx = 0.0
                    for q in range(lo, hi + 1):
                        sa += 1.0 / depth[q]
                        sb += (q - c) / depth[q]
                        sxx += (q - c) * (q - c)
                    a = sa / (2 * k + 1)
                    b = sb / sxx
                    for q in range(lo, hi + 1):
                        if abs(a + b * (q - c) - 1.0 / depth[q]) > quantum + 0.002 / depth[c]:
                            ok = False
                            break
                    if ok and a - b > 0 and a + b > 0:
                        x0, x1 = 1.0 / (a - b), 1.0 / (a + b)
                        dx = x1 - x0
                        dy = x1 * (0.5 * W - 1.5 - c) / focal - x0 * (0.5 * W + 0.5 - c) / focal
                        n = math.hypot(dx, dy)
                        if n > 1e-9:
                            tang[c, 0] = dx / n
                            tang[c, 1] = dy / n
                            break
                k //= 2
        return pts, tang
    # Wall direction at each column from its neighbours two columns away, where depth is smooth.
    for c in range(2, W - 2):
        a, b = c - 2, c + 2
        ok = True
        for q in range(a, b + 1):
            if depth[q] != depth[q]:
                ok = False
        if not ok:
            continue
        # inverse depth is affine in the column on a plane: reject corners and jumps
        i0, i1, i2 = 1.0 / depth[a], 1.0 / depth[c], 1.0 / depth[b]
        if abs(i0 + i2 - 2.0 * i1) > 0.02 * i1 + 0.004:
            continue
        dx = pts[b, 0] - pts[a, 0]
        dy = pts[b, 1] - pts[a, 1]
        n = math.hypot(dx, dy)
        if n < 1e-6:
            continue
        tang[c, 0] = dx / n
        tang[c, 1] = dy / n
    return pts, tang


@numba.njit(cache=True)
def rare_columns(depth, desc, alike_max, rare_max, shade_free=False):
    """bool [W]: columns with a depth whose descriptor at most `rare_max` of the image's columns
    with a depth match within `alike_max` (a picture, another room through a door: the plain
    walls of one room look alike everywhere, so only these pin a motion down). `shade_free`:
    compared over each column's own mean brightness (times the image's), so that the two faces
    of one wall, 1.0 and 0.8 bright in the renderer, are one kind."""
    W = depth.shape[0]
    rare = np.zeros(W, np.bool_)
    n_valid = 0
    for c in range(W):
        if depth[c] == depth[c]:
            n_valid += 1
    if shade_free:
        desc = shade_normalised(desc)
    dist = _desc_dists(desc, desc)
    for c in range(W):
        if depth[c] != depth[c]:
            continue
        alike = 0
        for c2 in range(W):
            if depth[c2] == depth[c2] and dist[c, c2] <= alike_max:
                alike += 1
        rare[c] = alike <= rare_max * n_valid
    return rare


RARE_CONFIDENCE, RARE_SCORE = 1, 2  # the bits of `rare_codes`


@numba.njit(cache=True)
def rare_codes(depth, desc, alike_max, rare_max, shade_free=0):
    """int8 [W]: per column, `RARE_CONFIDENCE` where it looks rare for the confidence's count of
    rare agreements, plus `RARE_SCORE` where it does for the motion's score (`rare_columns`;
    `shade_free` holds the bits that compare shade-free descriptors, the others compare
    colours)."""
    colour = rare_columns(depth, desc, alike_max, rare_max, False)
    free = rare_columns(depth, desc, alike_max, rare_max, True) if shade_free else colour
    out = np.zeros(depth.shape[0], np.int8)
    for bit in (RARE_CONFIDENCE, RARE_SCORE):
        rare = free if shade_free & bit else colour
        for c in range(depth.shape[0]):
            if rare[c]:
                out[c] += bit
    return out


@numba.njit(cache=True)
def shade_normalised(desc):
    """float64 [W, D]: each column's descriptor over its mean (over its finite entries), times
    the mean of those means; a column with no finite entry stays NaN."""
    W, D = desc.shape[0], desc.shape[1]
    out = np.full((W, D), np.nan)
    means = np.full(W, np.nan)
    total = 0.0
    n_cols = 0
    for c in range(W):
        acc = 0.0
        n = 0
        for k in range(D):
            if desc[c, k] == desc[c, k]:
                acc += desc[c, k]
                n += 1
        if n and acc > 0.0:
            means[c] = acc / n
            total += acc / n
            n_cols += 1
    if n_cols == 0:
        return out
    scale = total / n_cols
    for c in range(W):
        if means[c] == means[c]:
            for k in range(D):
                out[c, k] = desc[c, k] / means[c] * scale
    return out


@numba.njit(cache=True, inline="always")
def _rows(H, focal, cam_h, wall_h):
    """(the horizon's row coordinate, the rows above it, the wall top's row offset x depth) of an
    image H rows tall."""
    hz = 0.5 * H
    n_up = 0
    while n_up < H and n_up + 0.5 < hz:
        n_up += 1
    return hz, n_up, (wall_h - cam_h) * focal


@numba.njit(cache=True)
def column_depths(img, s, focal, cam_h, wall_h, c_lo, c_hi, lattices):
    """float64 [W]: each column's perpendicular wall depth from the wall's top edge (NaN: none;
    a column whose top row is already wall gets one from its texture where `lattices` has rows)."""
    H, W = img.shape[0], img.shape[1]
    hz, n_up, top_k = _rows(H, focal, cam_h, wall_h)
    depth = np.full(W, np.nan)
    for c in range(W):
        lo = np.full(3, -1e9)
        hi = np.full(3, 1e9)
        _interval_ok(img, 0, c, s, lo, hi, 0.25)
        if not _in_ceiling_range(lo, hi, c_lo, c_hi):
            # the top row is no ceiling: a wall nearer than top_k / (hz - 0.5)
            if lattices.shape[0]:
                depth[c] = _texture_depth(img, c, focal, cam_h, lattices)
            continue
        e = _edge_row(img, c, s, n_up, c_lo, c_hi, 3, 0.25)
        if e >= n_up or e < 1:
            continue
        depth[c] = top_k / (hz - e)
    return depth


@numba.njit(cache=True)
def describe_columns(
    img, depth, focal, cam_h, wall_h, fog, bands, alike_max, rare_max, window=0, shade_free=0
):  # fmt: skip
    """The analysis of one image whose per-column depth is given (`column_depths`, or a near
    wall's plane): the tuple `analyse_image` returns."""
    H, W = img.shape[0], img.shape[1]
    hz, n_up, top_k = _rows(H, focal, cam_h, wall_h)
    # one pixel row of the wall's top edge, in inverse depth
    pts, tang = column_geometry(depth, focal, window, 0.75 / top_k)
    nb = bands.shape[0]
    desc = np.full((W, 3 * nb), np.nan)
    for c in range(W):
        t = depth[c]
        if t != t:
            continue
        q = focal / t
        fogc = (1.0 + fog * t) / 255.0
        for bi in range(nb):
            z_lo, z_hi = bands[bi, 0], bands[bi, 1]
            r_a = math.ceil(hz - 0.5 + (cam_h - z_hi) * q)
            r_b = math.floor(hz - 0.5 + (cam_h - z_lo) * q)
            if r_a > r_b:
                r_a = r_b = math.floor(hz + (cam_h - 0.5 * (z_lo + z_hi)) * q)
            r_a = max(r_a, 0)
            r_b = min(r_b, H - 1)
            acc0 = acc1 = acc2 = 0.0
            n = 0
            for r in range(r_a, r_b + 1):
                acc0 += img[r, c, 0]
                acc1 += img[r, c, 1]
                acc2 += img[r, c, 2]
                n += 1
            if n == 0:
                continue
            desc[c, 3 * bi] = acc0 / n * fogc
            desc[c, 3 * bi + 1] = acc1 / n * fogc
            desc[c, 3 * bi + 2] = acc2 / n * fogc
    # Floor samples below each second column's wall, fog removed: the floor's pattern is fixed in
    # the world, so a motion must carry them onto the same colours in the other image.
    ns = 0
    fpts = np.empty((W * H // 4, 2))
    fcol = np.empty((W * H // 4, 3))
    for c in range(1, W, 2):
        t = depth[c]
        if t != t:
            continue
        r0 = max(math.ceil(hz - 0.5 + cam_h * focal / t) + 1, n_up + 1)
        for r in range(r0, H - 2, 2):
            # only pattern edges carry evidence (a plain floor agrees with any motion)
            e = 0
            for ch in range(3):
                e = max(e, abs(int(img[r, c, ch]) - int(img[r + 2, c, ch])))
                if c + 2 < W:
                    e = max(e, abs(int(img[r, c, ch]) - int(img[r, c + 2, ch])))
            if e < 12:
                continue
            ft = cam_h * focal / (r + 0.5 - hz)
            fpts[ns, 0] = ft
            fpts[ns, 1] = ft * (0.5 * W - 0.5 - c) / focal
            k = (1.0 + fog * ft) / 255.0
            fcol[ns, 0] = img[r, c, 0] * k
            fcol[ns, 1] = img[r, c, 1] * k
            fcol[ns, 2] = img[r, c, 2] * k
            ns += 1
    # Columns that look rare in this image (a picture, another room through a door).
    rare = rare_codes(depth, desc, alike_max, rare_max, shade_free)
    # Keep the floor samples whose colour is frequent among them: the floor's two colours cover
    # most of the image's lower part; a furniture block (not on the floor plane) is dropped.
    hist = np.zeros(16 * 16 * 16, np.int64)
    bins = np.empty(ns, np.int64)
    for i in range(ns):
        b = 0
        for ch in range(3):
            b = b * 16 + min(max(math.floor(fcol[i, ch] * 16.0), 0), 15)
        bins[i] = b
        hist[b] += 1
    keep = 0
    for i in range(ns):
        if hist[bins[i]] >= 0.1 * ns:
            fpts[keep] = fpts[i]
            fcol[keep] = fcol[i]
            keep += 1
    return depth, pts, tang, desc, fpts[:keep], fcol[:keep], img, rare


@numba.njit(cache=True)
def analyse_image(
    img, s, focal, cam_h, wall_h, fog, c_lo, c_hi, bands, lattices, alike_max, rare_max,
    window=0, shade_free=0,
):  # fmt: skip
    """Per column of one image: depth (NaN: none), point (fwd, left), unit wall direction
    (NaN: none), descriptor [W, 3 * bands], floor samples and their colours, the image and
    per column rare codes (`rare_codes`; `shade_free`: its bits) (`column_depths`, then
    `describe_columns`)."""
    depth = column_depths(img, s, focal, cam_h, wall_h, c_lo, c_hi, lattices)
    return describe_columns(
        img, depth, focal, cam_h, wall_h, fog, bands, alike_max, rare_max, window, shade_free
    )


# ---------------------------------------------------------------------------------------------
# Step 1b (`near_wall=true`): a goal image that faces a wall nearer than about 1.27 m.
#
# Such a wall fills its columns from top to bottom (the camera is at half the wall's height), so
# they get no depth from a top edge. The row just below the horizon sees the wall at about camera
# height whatever its distance, and the renderer's fog makes its colour the wall's colour times
# 1 / (1 + fog * depth): a view column whose depth is known gives that wall colour, so a goal
# column of the same wall face gets its depth from the ratio (to within the colours' uint8 steps).
# The near wall is one plane, or two at a corner: the planes that most goal columns agree with,
# over a grid of distances and normal angles, give those columns a depth, and the usual fit runs
# on the goal image described with that depth, in bands of height that a wall 0.15 m away still
# shows in full.

NEAR_BANDS = ((1.1, 1.25), (1.25, 1.4))  # world heights of the near-wall descriptor (m)
NEAR_DEPTHS = (0.1, 0.02, 60)  # the depth bins of the fog check: first (m), width (m), count
# the planes tried: distance (m) and normal angle (radians) grids
NEAR_GRID_D = np.arange(0.12, 1.2801, 0.02)
NEAR_GRID_PHI = np.radians(np.arange(-60.0, 60.01, 2.5))


@numba.njit(cache=True)
def plane_depth(d, phi, focal, W):
    """float64 [W]: the perpendicular depth at which each column's ray meets the vertical plane
    n . p = d (n = (cos phi, sin phi) in the camera's (forward, left) frame: phi is the angle of
    the plane's normal, positive to the left); NaN where the ray runs parallel or away from it."""
    out = np.full(W, np.nan)
    cp, sp = math.cos(phi), math.sin(phi)
    for c in range(W):
        den = cp + sp * (0.5 * W - 0.5 - c) / focal
        if den > 1e-9:
            out[c] = d / den
    return out


@numba.njit(cache=True)
def fog_depth_bins(gimg, gdepth, vimg, vdepth, fog, top_k, z0, bin_w, nb):
    """bool [W, nb]: for each goal column without a depth, the depth bins [z0 + k bin_w,
    z0 + (k + 1) bin_w) that the fog allows against some view column with a depth: the wall's
    colour at camera height (the row below the horizon), fog removed with the view's depth (give
    or take one row of its top edge), against the goal's colour there, channel by channel, with
    both colours' uint8 truncation."""
    H, W = gimg.shape[0], gimg.shape[1]
    r = H // 2
    out = np.zeros((W, nb), np.bool_)
    vlo = np.zeros((W, 3))
    vhi = np.zeros((W, 3))
    vok = np.zeros(W, np.bool_)
    for j in range(W):
        dv = vdepth[j]
        if dv != dv:
            continue
        vok[j] = True
        slack = 0.5 * dv * dv / top_k
        f_lo = 1.0 / (1.0 + fog * (dv + slack))
        f_hi = 1.0 / (1.0 + fog * max(dv - slack, 0.0))
        for ch in range(3):
            x = float(vimg[r, j, ch])
            vlo[j, ch] = x / f_hi
            vhi[j, ch] = (x + 1.0) / f_lo if x < 255.0 else np.inf
    z_end = z0 + nb * bin_w
    for i in range(W):
        if gdepth[i] == gdepth[i]:
            continue
        for j in range(W):
            if not vok[j]:
                continue
            lo = 1.0 / (1.0 + fog * z_end)  # the goal column's fog factor, within the bins
            hi = 1.0 / (1.0 + fog * z0)
            for ch in range(3):
                x = float(gimg[r, i, ch])
                lo = max(lo, x / vhi[j, ch])
                if x < 255.0 and vlo[j, ch] > 0:
                    hi = min(hi, (x + 1.0) / vlo[j, ch])
            if lo >= hi:
                continue
            k0 = max(math.floor(((1.0 / hi - 1.0) / fog - z0) / bin_w), 0)
            k1 = min(math.floor(((1.0 / lo - 1.0) / fog - z0) / bin_w), nb - 1)
            for k in range(k0, k1 + 1):
                out[i, k] = True
    return out


@numba.njit(cache=True)
def _plane_hits(bins, use, d, phi, focal, z0, bin_w, hit):
    """Columns `use` whose depth on plane (d, phi) lies in one of their allowed bins (into `hit`)."""
    W, nb = bins.shape
    cp, sp = math.cos(phi), math.sin(phi)
    n = 0
    for c in range(W):
        hit[c] = False
        if not use[c]:
            continue
        den = cp + sp * (0.5 * W - 0.5 - c) / focal
        if den <= 1e-9:
            continue
        k = math.floor((d / den - z0) / bin_w)
        if 0 <= k < nb and bins[c, k]:
            hit[c] = True
            n += 1
    return n


@numba.njit(cache=True)
def _best_plane(bins, use, focal, z0, bin_w, ds, phis, hit):
    """(columns agreeing, d, phi) of the grid plane most columns `use` agree with (`ds` an
    even grid; ties: the first angle, then the first distance), refined by a line fitted to the
    inverse depth at the centres of the agreeing columns' runs of allowed bins; fills `hit` with
    the grid plane's columns. Votes: at each angle, a column's run of allowed depth bins is a
    range of plane distances (depth times the ray's cosine to the normal), counted at once."""
    W, nb = bins.shape
    runs = np.empty((W, nb, 2), np.int64)  # each column's runs of allowed bins [k0, k1)
    n_runs = np.zeros(W, np.int64)
    for c in range(W):
        if not use[c]:
            continue
        k = 0
        while k < nb:
            if not bins[c, k]:
                k += 1
                continue
            runs[c, n_runs[c], 0] = k
            while k < nb and bins[c, k]:
                k += 1
            runs[c, n_runs[c], 1] = k
            n_runs[c] += 1
    nd = ds.shape[0]
    d0, step = ds[0], ds[1] - ds[0]
    votes = np.zeros(nd + 1, np.int64)
    best_n, best_d, best_phi = 0, np.nan, np.nan
    for b in range(phis.shape[0]):
        cp, sp = math.cos(phis[b]), math.sin(phis[b])
        votes[:] = 0
        for c in range(W):
            if n_runs[c] == 0:
                continue
            den = cp + sp * (0.5 * W - 0.5 - c) / focal
            if den <= 1e-9:
                continue
            for q in range(n_runs[c]):
                lo = den * (z0 + runs[c, q, 0] * bin_w)
                hi = den * (z0 + runs[c, q, 1] * bin_w)
                a0 = max(math.ceil((lo - d0) / step), 0)
                a1 = min(math.ceil((hi - d0) / step), nd)
                if a0 < a1:
                    votes[a0] += 1
                    votes[a1] -= 1
        n = 0
        for a in range(nd):
            n += votes[a]
            if n > best_n:
                best_n, best_d, best_phi = n, ds[a], phis[b]
    if best_n == 0:
        return 0, best_d, best_phi
    _plane_hits(bins, use, best_d, best_phi, focal, z0, bin_w, hit)
    cp, sp = math.cos(best_phi), math.sin(best_phi)
    s1 = sx = sxx = sy = sxy = 0.0
    for c in range(W):
        if not hit[c]:
            continue
        x = (0.5 * W - 0.5 - c) / focal
        k = math.floor((best_d / (cp + sp * x) - z0) / bin_w)
        k0, k1 = k, k
        while k0 > 0 and bins[c, k0 - 1]:
            k0 -= 1
        while k1 < nb - 1 and bins[c, k1 + 1]:
            k1 += 1
        y = 1.0 / (z0 + 0.5 * (k0 + k1 + 1) * bin_w)
        s1 += 1.0
        sx += x
        sxx += x * x
        sy += y
        sxy += x * y
    det = s1 * sxx - sx * sx
    if det > 1e-12:
        # 1 / z = (cos phi + sin phi x) / d
        ca = (sxx * sy - sx * sxy) / det
        cb = (s1 * sxy - sx * sy) / det
        if ca > 0:
            return best_n, 1.0 / math.hypot(ca, cb), math.atan2(cb, ca)
    return best_n, best_d, best_phi


@numba.njit(cache=True)
def near_wall_depth(gimg, gdepth, vimg, vdepth, focal, fog, top_k, ds, phis, min_cols, planes):
    """float64 [W]: the goal image's depth with its columns that had none given one from up to
    `planes` planes (each agreed with by at least `min_cols` of them through `fog_depth_bins`,
    the first the most; NaN: no plane's), and the planes' (d, phi) [planes, 2] (NaN: none)."""
    z0, bin_w, nb = NEAR_DEPTHS
    W = gimg.shape[1]
    bins = fog_depth_bins(gimg, gdepth, vimg, vdepth, fog, top_k, z0, bin_w, nb)
    depth = gdepth.copy()
    use = np.zeros(W, np.bool_)
    for c in range(W):
        use[c] = gdepth[c] != gdepth[c]
    hit = np.zeros(W, np.bool_)
    found = np.full((planes, 2), np.nan)
    for q in range(planes):
        n, d, phi = _best_plane(bins, use, focal, z0, bin_w, ds, phis, hit)
        if n < min_cols:
            break
        found[q, 0] = d
        found[q, 1] = phi
        z = plane_depth(d, phi, focal, W)
        for c in range(W):
            if hit[c]:
                depth[c] = z[c]
                use[c] = False
    return depth, found


# ---------------------------------------------------------------------------------------------
# Step 3-5: correspondences, proposals, dense verification, refinement.


@numba.njit(cache=True)
def _desc_dist(a, i, b, j):
    d = 0.0
    n = a.shape[1]
    for k in range(n):
        x = a[i, k]
        y = b[j, k]
        if x != x or y != y:
            return 1e9
        d += abs(x - y)
    return d / n


@numba.njit(cache=True)
def _desc_dists(gdesc, vdesc):
    """float64 [W, W]: `_desc_dist` of every goal column (rows) to every view column, computed
    once per pair (the proposals and every motion's verification look them up)."""
    n, D = vdesc.shape[0], vdesc.shape[1]
    vt = np.ascontiguousarray(vdesc.T)  # [D, W]: the inner loop runs along view columns
    v_ok = np.ones(n, np.bool_)
    for j in range(n):
        for k in range(D):
            if vdesc[j, k] != vdesc[j, k]:
                v_ok[j] = False
    out = np.full((gdesc.shape[0], n), 1e9)
    acc = np.empty(n)
    for i in range(gdesc.shape[0]):
        ok = True
        for k in range(D):
            if gdesc[i, k] != gdesc[i, k]:
                ok = False
        if not ok:
            continue
        acc[:] = 0.0
        for k in range(D):  # the same sums, in the same order, as `_desc_dist`
            x = gdesc[i, k]
            for j in range(n):
                acc[j] += abs(x - vt[k, j])
        for j in range(n):
            if v_ok[j]:
                out[i, j] = acc[j] / D
    return out


@numba.njit(cache=True)
def _normals(pts, tang):
    """float64 [W, 2]: each column's unit wall normal turned towards its camera (NaN: no wall
    direction), computed once per image of a pair for every motion's verification."""
    out = np.full(tang.shape, np.nan)
    for k in range(tang.shape[0]):
        if tang[k, 0] == tang[k, 0]:
            nx, ny = -tang[k, 1], tang[k, 0]
            if nx * pts[k, 0] + ny * pts[k, 1] > 0:
                nx, ny = -nx, -ny
            out[k, 0] = nx
            out[k, 1] = ny
    return out


@numba.njit(cache=True, inline="always")
def _verify(
    th, tx, ty, gpts, gnorm, grare, vdepth, dist, swap, focal, W, depth_tol, verify_max, inl_g,
    inl_v, step=1,
):  # fmt: skip
    """(agreements, contradictions, columns predicted in view, agreements at columns rare for the
    confidence, agreements at columns rare for the score: `rare_codes`' bits in `grare`) of
    motion (th, tx, ty); fills the inlier column pairs. A goal wall that the motion turns away
    from the view (the view would see its back) is a contradiction. `gnorm`: the goal walls'
    normals turned towards the goal camera (`_normals`). `dist` holds the descriptor
    distances (`_desc_dists`) of goal column k to view column j at [k, j], or at [j, k] when
    `swap` (the inverse motion, view columns carried into the goal image). Only every `step`-th
    goal column is checked (a preview of the motion)."""
    ct, st = math.cos(th), math.sin(th)
    n_in = 0
    n_con = 0
    n_vis = 0
    n_rare = 0
    n_rare_s = 0
    for k in range(0, gpts.shape[0], step):
        gx = gpts[k, 0]
        if gx != gx:
            continue
        gy = gpts[k, 1]
        px = ct * gx - st * gy + tx
        py = st * gx + ct * gy + ty
        if px < 0.3:
            continue
        nx = gnorm[k, 0]
        if nx == nx:
            # the wall's normal towards the goal camera, moved into the view's frame
            ny = gnorm[k, 1]
            if (ct * nx - st * ny) * -px + (st * nx + ct * ny) * -py < 0:
                cv = 0.5 * W - 0.5 - focal * py / px
                if -0.5 <= cv <= W - 0.5:
                    n_vis += 1
                    n_con += 1
                continue
        cv = 0.5 * W - 0.5 - focal * py / px
        if cv < -0.5 or cv > W - 0.5:
            continue
        j0 = math.floor(cv + 0.5)
        tol = depth_tol * px + 0.1
        best = -1
        best_d = 1e9
        seen_far = False
        seen_near = False
        looks_else = False
        for j in range(max(j0 - 1, 0), min(j0 + 2, W)):
            dv = vdepth[j]
            if dv != dv:
                seen_near = True  # the view has a wall nearer than its depth range here
                continue
            if abs(dv - px) <= tol:
                d = dist[j, k] if swap else dist[k, j]
                if d <= verify_max and d < best_d:
                    best = j
                    best_d = d
                elif d > 2.5 * verify_max:
                    looks_else = True
            elif dv > px + tol:
                seen_far = True
            else:
                seen_near = True
        n_vis += 1
        if best >= 0:
            inl_g[n_in] = k
            inl_v[n_in] = best
            n_in += 1
            if grare[k] & RARE_CONFIDENCE:
                n_rare += 1
            if grare[k] & RARE_SCORE:
                n_rare_s += 1
        elif (seen_far or looks_else) and not seen_near:
            n_con += 1  # the view sees through the goal's wall, or the wall looks different
    return n_in, n_con, n_vis, n_rare, n_rare_s


@numba.njit(cache=True)
def _procrustes(gpts, vpts, inl_g, inl_v, n):
    """Least-squares 2-D rigid motion taking goal points onto view points (th, tx, ty)."""
    mgx = mgy = mvx = mvy = 0.0
    for i in range(n):
        mgx += gpts[inl_g[i], 0]
        mgy += gpts[inl_g[i], 1]
        mvx += vpts[inl_v[i], 0]
        mvy += vpts[inl_v[i], 1]
    mgx /= n
    mgy /= n
    mvx /= n
    mvy /= n
    sxx = sxy = 0.0
    for i in range(n):
        ax = gpts[inl_g[i], 0] - mgx
        ay = gpts[inl_g[i], 1] - mgy
        bx = vpts[inl_v[i], 0] - mvx
        by = vpts[inl_v[i], 1] - mvy
        sxx += ax * bx + ay * by
        sxy += ax * by - ay * bx
    th = math.atan2(sxy, sxx)
    ct, st = math.cos(th), math.sin(th)
    return th, mvx - (ct * mgx - st * mgy), mvy - (st * mgx + ct * mgy)


@numba.njit(cache=True)
def _floor_check(
    th, tx, ty, fpts, fcol, vimg, vdepth, focal, cam_h, fog, agree_max, differ_min, step=1
):
    """(agreeing, differing) floor samples of the goal image under motion (th, tx, ty), among those
    that land on the view's visible floor (every `step`-th sample)."""
    H, W = vimg.shape[0], vimg.shape[1]
    hz = 0.5 * H
    ct, st = math.cos(th), math.sin(th)
    agree = 0
    differ = 0
    for i in range(0, fpts.shape[0], step):
        px = ct * fpts[i, 0] - st * fpts[i, 1] + tx
        py = st * fpts[i, 0] + ct * fpts[i, 1] + ty
        if px < 0.3:
            continue
        c = math.floor(0.5 * W - 0.5 - focal * py / px + 0.5)
        r = math.floor(hz - 0.5 + cam_h * focal / px + 0.5)
        if c < 0 or c >= W or r >= H or r < 0:
            continue
        dv = vdepth[c]
        if dv != dv or px > dv * 0.97:
            continue  # behind (or at) the view's wall there
        k = (1.0 + fog * px) / 255.0
        d = 1e9
        for rr in range(max(r - 1, 0), min(r + 2, H)):
            for cc in range(max(c - 1, 0), min(c + 2, W)):
                dd = 0.0
                for ch in range(3):
                    dd = max(dd, abs(vimg[rr, cc, ch] * k - fcol[i, ch]))
                d = min(d, dd)
        if d <= agree_max:
            agree += 1
        elif d >= differ_min:
            differ += 1
    return agree, differ


@numba.njit(cache=True, inline="always")
def _two_way(
    th, tx, ty, g, v, gnorm, vnorm, dist, focal, W, depth_tol, verify_max, inl_g, inl_v, tmp_a,
    tmp_b, step=1,
):  # fmt: skip
    """Verify a motion both ways: goal columns moved into the view, and view columns moved into
    the goal image by the inverse motion. (goal->view agreements, total agreements, total
    contradictions, goal columns predicted in view, total agreements at columns rare for the
    confidence, and for the score); fills the goal->view inlier pairs. `step` > 1: every
    `step`-th column of each image (a preview)."""
    n_in, n_con, n_vis, n_rare, s_rare = _verify(
        th, tx, ty, g[1], gnorm, g[7], v[0], dist, False, focal, W, depth_tol, verify_max,
        inl_g, inl_v, step,
    )  # fmt: skip
    ct, st = math.cos(th), math.sin(th)
    ix = -(ct * tx + st * ty)
    iy = -(-st * tx + ct * ty)
    m_in, m_con, _, m_rare, t_rare = _verify(
        -th, ix, iy, v[1], vnorm, v[7], g[0], dist, True, focal, W, depth_tol, verify_max,
        tmp_a, tmp_b, step,
    )  # fmt: skip
    # Each camera must stand in the other's free space: not behind a wall the other one sees.
    behind = 0
    for ox, oy, depth in ((tx, ty, v[0]), (ix, iy, g[0])):
        if ox > 0.3:
            cv = 0.5 * W - 0.5 - focal * oy / ox
            if -0.5 <= cv <= W - 0.5:
                d = depth[min(max(math.floor(cv + 0.5), 0), W - 1)]
                if d == d and d < ox - (depth_tol * ox + 0.1):
                    behind += (W // 8) // step
    return n_in, n_in + m_in, n_con + m_con + behind, n_vis, n_rare + m_rare, s_rare + t_rare


@numba.njit(cache=True)
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


STATS = ("inliers", "contradictions", "in_view_columns", "second_score", "rare_inliers",
         "bearing", "range", "score", "floor", "goal_columns", "heading")  # fmt: skip
N_STATS = len(STATS)  # a plain int for the kernels


@numba.njit(cache=True, inline="always")
def _motion_terms(th, tx, ty, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b, step):
    """(goal->view agreements, contradictions, goal columns in view, rare agreements (for the
    confidence), score, floor term) of a motion. Score: agreements both ways, plus `rare_weight`
    per agreement at a column rare for the score (`RARE_SCORE`), minus contradictions, plus the
    floor term (the share of agreeing minus differing goal floor samples, scaled to the image
    width). `step` > 1: a preview on every `step`-th column and floor sample (`_search`)."""
    depth_tol, verify_max, cw, cam_h, fog, floor_w, rare_w = (
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
        p[5],
        p[6],
    )
    n_in, both, con, n_vis, n_rare, s_rare = _two_way(
        th, tx, ty, g, v, nrm[0], nrm[1], dist, focal, W, depth_tol, verify_max, inl_g, inl_v,
        tmp_a, tmp_b, step,
    )  # fmt: skip
    fl = 0.0
    if floor_w > 0 and g[4].shape[0] > 0:
        a, d = _floor_check(th, tx, ty, g[4], g[5], v[6], v[0], focal, cam_h, fog, 0.05, 0.12, step)
        fl = W * (a - d) * step / g[4].shape[0]
    return n_in, con, n_vis, n_rare, both + rare_w * s_rare - cw * con + floor_w * fl, fl


@numba.njit(cache=True)
def _motion_score(th, tx, ty, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b):
    """float64 [len(STATS)] of a motion verified in full (`_motion_terms`; second_score left 0)."""
    n_in, con, n_vis, n_rare, score, fl = _motion_terms(
        th, tx, ty, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b, 1
    )
    out = np.zeros(N_STATS)
    out[0] = n_in
    out[1] = con
    out[2] = n_vis
    out[4] = n_rare
    out[5] = math.atan2(ty, tx)
    out[6] = math.hypot(tx, ty)
    out[7] = score
    out[8] = fl
    out[10] = _wrap(th)  # the goal camera's heading in the view's frame
    return out


@numba.njit(cache=True)
def _far(a, b):
    """Whether motions a and b (th, tx, ty) put the goal elsewhere: > 20 degrees or 0.75 m apart."""
    return abs(_wrap(a[0] - b[0])) > 0.35 or math.hypot(a[1] - b[1], a[2] - b[2]) > 0.75


@numba.njit(cache=True)
def _proposals(g, v, dist, W, candidates, match_max, stride):
    """float64 [n, 3]: the rigid motions (th, tx, ty) that `fit_pair` verifies. Every `stride`-th
    goal column with a wall direction, against its `candidates` nearest view columns by
    descriptor (within `match_max`); the wall's normal, turned towards each camera, fixes the
    rotation."""
    gpts, gtang = g[1], g[2]
    vpts, vtang = v[1], v[2]
    cand_j = np.empty(candidates, np.int64)
    cand_d = np.empty(candidates)
    hyps = np.empty((W * candidates, 3))
    nh = 0
    for i in range(0, W, stride):
        if gtang[i, 0] != gtang[i, 0]:
            continue
        cand_j[:] = -1
        cand_d[:] = 1e9
        for j in range(W):
            if vtang[j, 0] != vtang[j, 0]:
                continue
            d = dist[i, j]
            if d > match_max or d >= cand_d[candidates - 1]:
                continue
            q = candidates - 1
            while q > 0 and cand_d[q - 1] > d:
                cand_d[q] = cand_d[q - 1]
                cand_j[q] = cand_j[q - 1]
                q -= 1
            cand_d[q] = d
            cand_j[q] = j
        ngx, ngy = -gtang[i, 1], gtang[i, 0]
        if ngx * gpts[i, 0] + ngy * gpts[i, 1] > 0:
            ngx, ngy = -ngx, -ngy
        for q in range(candidates):
            j = cand_j[q]
            if j < 0:
                break
            nvx, nvy = -vtang[j, 1], vtang[j, 0]
            if nvx * vpts[j, 0] + nvy * vpts[j, 1] > 0:
                nvx, nvy = -nvx, -nvy
            th = math.atan2(nvy, nvx) - math.atan2(ngy, ngx)
            ct, st = math.cos(th), math.sin(th)
            hyps[nh, 0] = th
            hyps[nh, 1] = vpts[j, 0] - (ct * gpts[i, 0] - st * gpts[i, 1])
            hyps[nh, 2] = vpts[j, 1] - (st * gpts[i, 0] + ct * gpts[i, 1])
            nh += 1
    return hyps[:nh]


@numba.njit(cache=True)
def _search(g, v, focal, W, candidates, match_max, min_in, p, stride, preview_step=1, keep=0):
    """The search of one pair: (motions float64 [n, 3] from `_proposals`, their `_motion_score`
    rows float64 [n, len(STATS)], the descriptor distances, the normals, the goal image's columns
    with a depth). n = 0 where that count is below `min_in` (no fix). `preview_step` > 1 and more
    than `keep` proposals: each is first scored on every `preview_step`-th column; the `keep` best
    of that preview (ties: the earlier) are verified in full, and so are the `keep` best of it
    that are `_far` from the best of those (where `fit_pair` looks for the best other motion);
    the others' rows are zeros with a score of -inf (never chosen, never the best other
    motion)."""
    gdepth, gpts, gtang, gdesc = g[0], g[1], g[2], g[3]
    vpts, vtang, vdesc = v[1], v[2], v[3]
    n_goal = 0
    for k in range(W):
        if gdepth[k] == gdepth[k]:
            n_goal += 1
    if n_goal < min_in:  # nothing computed: no fix
        none = np.zeros((0, 2))
        return np.zeros((0, 3)), np.zeros((0, N_STATS)), np.zeros((0, 0)), (none, none), n_goal
    dist = _desc_dists(gdesc, vdesc)
    nrm = (_normals(gpts, gtang), _normals(vpts, vtang))
    hyps = _proposals(g, v, dist, W, candidates, match_max, stride)
    inl_g = np.empty(W, np.int64)
    inl_v = np.empty(W, np.int64)
    tmp_a = np.empty(W, np.int64)
    tmp_b = np.empty(W, np.int64)
    nh = hyps.shape[0]
    rows = np.empty((nh, N_STATS))
    if preview_step <= 1 or nh <= keep:
        for h in range(nh):
            rows[h] = _motion_score(
                hyps[h, 0], hyps[h, 1], hyps[h, 2], g, v, nrm, dist, focal, W, p, inl_g, inl_v,
                tmp_a, tmp_b,
            )  # fmt: skip
        return hyps, rows, dist, nrm, n_goal
    pre = np.empty(nh)
    for h in range(nh):
        pre[h] = -_motion_terms(
            hyps[h, 0], hyps[h, 1], hyps[h, 2], g, v, nrm, dist, focal, W, p, inl_g, inl_v,
            tmp_a, tmp_b, preview_step,
        )[4]  # fmt: skip
    order = np.argsort(pre, kind="mergesort")  # the preview's best first; ties: the earlier
    rows[:] = 0.0
    rows[:, 7] = -np.inf
    best = order[0]
    n_far = 0
    for q in range(nh):
        h = order[q]
        if q >= keep:
            # then the preview's best motions elsewhere, for the fit's best other motion
            if n_far == keep:
                break
            if not _far(hyps[h], hyps[best]):
                continue
            n_far += 1
        rows[h] = _motion_score(
            hyps[h, 0], hyps[h, 1], hyps[h, 2], g, v, nrm, dist, focal, W, p, inl_g, inl_v,
            tmp_a, tmp_b,
        )  # fmt: skip
        if q < keep and rows[h, 7] > rows[best, 7]:
            best = h
    return hyps, rows, dist, nrm, n_goal


@numba.njit(cache=True)
def fit_pair(
    g, v, focal, W, candidates, match_max, min_in, refine_iters, refine_slack, p, stride=1,
    preview_step=1, keep=0,
):  # fmt: skip
    """float64 [len(STATS)] of one pair from its two images' analyses (`STATS` names the entries:
    the best motion's goal->view agreements, contradictions, goal columns in view, the best other
    motion's score, rare agreements, the goal's bearing and range, the score, the floor term and
    the goal image's columns with a depth, the goal camera's heading relative to the view's).
    `p` = (depth_tol, verify_max, contradiction_weight, camera height, fog, floor_weight,
    rare_weight). Proposals come from every `stride`-th goal column; `preview_step`, `keep`: see
    `_search`. No proposal: zeros with a NaN range (and the goal's columns)."""
    gpts, vpts = g[1], v[1]
    hyps, rows, dist, nrm, n_goal = _search(
        g, v, focal, W, candidates, match_max, min_in, p, stride, preview_step, keep
    )
    nh = hyps.shape[0]
    if nh == 0:
        empty = np.zeros(N_STATS)
        empty[6] = np.nan
        empty[9] = n_goal
        return empty
    inl_g = np.empty(W, np.int64)
    inl_v = np.empty(W, np.int64)
    tmp_a = np.empty(W, np.int64)
    tmp_b = np.empty(W, np.int64)
    scores = rows[:, 7]
    best_h = 0
    for h in range(nh):
        if scores[h] > scores[best_h]:
            best_h = h
    th, tx, ty = hyps[best_h, 0], hyps[best_h, 1], hyps[best_h, 2]
    res = _motion_score(th, tx, ty, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b)
    # Least-squares refinement on the inliers, kept while it lowers the score by at most
    # `refine_slack` (the count of agreeing columns is coarse; the least-squares fit is not).
    for _ in range(refine_iters):
        if res[0] < 3:
            break
        th2, tx2, ty2 = _procrustes(gpts, vpts, inl_g, inl_v, int(res[0]))
        res2 = _motion_score(
            th2, tx2, ty2, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b
        )
        if res2[7] < res[7] - refine_slack * abs(res[7]):
            res = _motion_score(
                th, tx, ty, g, v, nrm, dist, focal, W, p, inl_g, inl_v, tmp_a, tmp_b
            )
            break
        th, tx, ty, res = th2, tx2, ty2, res2
    # The best proposal that puts the goal somewhere else (> 0.75 m or 20 degrees away).
    second = 0.0
    here = np.array([th, tx, ty])
    for h in range(nh):
        if _far(hyps[h], here) and scores[h] > second:
            second = scores[h]
    res[3] = second
    res[9] = n_goal
    return res


@dataclass
class GeometricLocalizer:
    """Training-free goal localiser for GridHouse images (see the module docstring)."""

    camera: Camera = field(default_factory=Camera)
    config: GeometricConfig = field(default_factory=GeometricConfig)
    name: str = "geometric"

    def __post_init__(self) -> None:
        self._shades = ceiling_shades(self.camera)
        lo, hi = CEILING_COLOURS
        self._c_range = (lo * 255.0 - 1.0, hi * 255.0 + 1.0)
        self._bands = np.asarray(BANDS, np.float64)
        self._lattices = TEXTURE_LATTICES if self.config.texture_depth else TEXTURE_LATTICES[:0]
        self._near_bands = np.asarray(NEAR_BANDS, np.float64)
        cfg = self.config
        self._shade_free = (
            RARE_SCORE * cfg.shade_free_score + RARE_CONFIDENCE * cfg.shade_free_confidence
        )

    def analyse(self, img: np.ndarray):
        """The analysis of one uint8 [H, W, 3] image: per column depth, point, wall direction and
        descriptor; floor samples and colours; the image; per column rare codes (`rare_codes`)."""
        cam, cfg = self.camera, self.config
        return analyse_image(
            img, self._shades, cam.focal, cam.camera_height, cam.wall_height, FOG,
            self._c_range[0], self._c_range[1], self._bands, self._lattices, cfg.verify_max,
            cfg.rare_max, cfg.tangent_window, self._shade_free,
        )  # fmt: skip

    def describe(self, img: np.ndarray, depth: np.ndarray, bands: np.ndarray):
        """`analyse`'s tuple of one image with a given per-column depth, in `bands` of height."""
        cam, cfg = self.camera, self.config
        return describe_columns(
            img, depth, cam.focal, cam.camera_height, cam.wall_height, FOG, bands,
            cfg.verify_max, cfg.rare_max, cfg.tangent_window, self._shade_free,
        )  # fmt: skip

    def near_wall_pair(self, g, v):
        """(goal, view) analyses for `fit_pair` of a goal image with too few columns with a
        depth (`near_wall_depth` against the view; both described in `NEAR_BANDS`), and the
        near wall's planes (d, phi) [near_wall_planes, 2] (NaN: none found)."""
        cam, cfg = self.camera, self.config
        top_k = (cam.wall_height - cam.camera_height) * cam.focal
        depth, planes = near_wall_depth(
            g[6], g[0], v[6], v[0], cam.focal, FOG, top_k, NEAR_GRID_D, NEAR_GRID_PHI,
            cfg.min_inliers, cfg.near_wall_planes,
        )  # fmt: skip
        bands = self._near_bands
        return self.describe(g[6], depth, bands), self.describe(v[6], v[0], bands), planes

    def estimate(self, goal_rgb: np.ndarray, rgb: np.ndarray) -> GoalEstimate:
        goal_rgb, rgb = check_images(self.camera, goal_rgb, rgb)
        return self.scores(self.statistics(goal_rgb, rgb))

    def statistics(self, goal_rgb: np.ndarray, rgb: np.ndarray) -> np.ndarray:
        """float64 [B, len(STATS)]: `fit_pair` of every pair (checked uint8 batches); with
        `near_wall`, a goal image with fewer than `near_wall_columns` columns with a depth is fitted
        through `near_wall_pair` where it finds a plane (its `goal_columns` stays the image's own
        count)."""
        goals, g = [], None
        for b in range(len(rgb)):
            if g is None or not np.array_equal(goal_rgb[b], goal_rgb[b - 1]):
                g = self.analyse(goal_rgb[b])  # a batch often repeats one goal image
            goals.append(g)
        fitted = [self.fitted_analyses(g, self.analyse(v)) for g, v in zip(goals, rgb)]
        stats = fit_batch([f[0] for f in fitted], [f[1] for f in fitted], self.camera, self.config)
        # a near-wall fit counts its goal image's own columns with a depth, not the plane's
        stats[:, STATS.index("goal_columns")] = [np.isfinite(g[0]).sum() for g in goals]
        return stats

    def fitted_analyses(self, g, v):
        """The (goal, view) analyses that `statistics` fits for one pair of `analyse` tuples: the
        near-wall ones (`near_wall_pair`) where `near_wall` is on, the goal image has fewer than
        `near_wall_columns` columns with a depth and a plane is found, else the two given."""
        cfg = self.config
        if not cfg.near_wall or np.isfinite(g[0]).sum() >= cfg.near_wall_columns:
            return g, v
        gs, vs, planes = self.near_wall_pair(g, v)
        if np.isnan(planes[0, 0]):  # no plane against this view: the edge depth's own fit
            return g, v
        return gs, vs

    def scores(self, stats: np.ndarray) -> GoalEstimate:
        """The estimate from `statistics` (see `estimate_from_stats`); with `near_wall`, the
        confidence of a near-wall fit times `near_wall_confidence`."""
        cfg = self.config
        est = estimate_from_stats(stats, cfg, self.camera.width)
        if cfg.near_wall and cfg.near_wall_confidence < 1.0:
            near = stats[:, STATS.index("goal_columns")] < cfg.near_wall_columns
            conf = np.where(near, cfg.near_wall_confidence * est.confidence, est.confidence)
            est = replace(est, confidence=conf)
        return est


def _score_params(camera: Camera, cfg: FitConfig) -> np.ndarray:
    """The `p` of `fit_pair` and `_motion_score`."""
    return np.array(
        [cfg.depth_tol, cfg.verify_max, cfg.contradiction_weight, camera.camera_height, FOG,
         cfg.floor_weight, cfg.rare_weight], np.float64,
    )  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _fit_pair_nogil(
    g, v, focal, W, candidates, match_max, min_in, refine_iters, refine_slack, p, stride,
    preview_step, keep,
):  # fmt: skip
    """`fit_pair`, run without Python's lock held (for `fit_batch`'s threads)."""
    return fit_pair(
        g, v, focal, W, candidates, match_max, min_in, refine_iters, refine_slack, p, stride,
        preview_step, keep,
    )  # fmt: skip


def fit_batch(goals, views, camera: Camera, cfg: FitConfig, threads: int = 1) -> np.ndarray:
    """float64 [B, len(STATS)]: `fit_pair` of every (goal, view) pair of analyses (the tuples
    `analyse_image` returns; `goals` may repeat one object). `threads` > 1 splits the pairs over
    that many threads (every `threads`-th pair to one; the same numbers)."""
    p = _score_params(camera, cfg)
    args = (
        camera.focal, camera.width, cfg.candidates, cfg.match_max, cfg.min_inliers,
        cfg.refine_iters, cfg.refine_slack, p, cfg.proposal_stride, cfg.preview_step,
        cfg.preview_keep,
    )  # fmt: skip
    if threads > 1:
        pairs = list(zip(goals, views, strict=True))
        out = np.zeros((len(pairs), len(STATS)))

        def part(t: int) -> None:
            for i in range(t, len(pairs), threads):
                out[i] = _fit_pair_nogil(*pairs[i], *args)

        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(part, range(threads)))
        return out
    rows = [fit_pair(g, v, *args) for g, v in zip(goals, views, strict=True)]
    return np.stack(rows) if rows else np.zeros((0, len(STATS)))


def fit_proposals(g, v, camera: Camera, cfg: FitConfig) -> tuple[np.ndarray, np.ndarray]:
    """Every motion `fit_pair` verifies for one pair of analyses, before it picks and refines the
    best: (float64 [n, 3] motions (th, tx, ty), float64 [n, len(STATS)] their verification, with
    `second_score` 0 and the goal image's columns with a depth). For analyses of the search
    (e.g. whether any proposal is right); n = 0 where the goal image has fewer than
    `cfg.min_inliers` columns with a depth, as `fit_pair` gives no fix there."""
    hyps, rows, _, _, n_goal = _search(
        g, v, camera.focal, camera.width, cfg.candidates, cfg.match_max, cfg.min_inliers,
        _score_params(camera, cfg), cfg.proposal_stride, cfg.preview_step, cfg.preview_keep,
    )  # fmt: skip
    rows[:, STATS.index("goal_columns")] = n_goal
    return hyps, rows


def in_view_features(stats: np.ndarray, width: int, floor_weight: float) -> np.ndarray:
    """float64 [B, len(IN_VIEW_FEATURES)] of `fit_batch`'s statistics, counts and scores as a
    share of the image's `width` columns: agreements, contradictions, the score without its floor
    term (`floor_weight` x floor), the floor term where it agrees (a floor that disagrees is no
    evidence: a furniture top in the goal image passes for floor), the goal image's columns with
    a depth; then, unscaled, the ambiguity (the best other motion's score over the best one's),
    log(1 + agreements) (the first agreements say more than the last) and the fitted goal's
    bearing off the view's axis, in radians (a goal camera fitted far to the side, or behind,
    seldom shares the view: the fit found wall that looks alike)."""
    col = {name: stats[:, i] for i, name in enumerate(STATS)}
    col["wall_score"] = col["score"] - floor_weight * col["floor"]
    col["floor_agreement"] = np.maximum(col["floor"], 0.0)
    col["ambiguity"] = col["second_score"] / np.maximum(col["score"], 1.0)
    col["log_inliers"] = np.log1p(col["inliers"])
    col["abs_bearing"] = np.abs(col["bearing"])
    unscaled = ("ambiguity", "log_inliers", "abs_bearing")
    return np.stack([col[k] if k in unscaled else col[k] / width for k in IN_VIEW_FEATURES], axis=1)


def fit_in_view_weights(
    stats: np.ndarray, seen: np.ndarray, width: int, floor_weight: float, l2: float = 1.0
):
    """Logistic weights (intercept, then one per `IN_VIEW_FEATURES`) for "shares the goal view"
    (`seen`, bool [B]) from `fit_batch`'s statistics: Newton's method on the log-likelihood with
    an L2 penalty `l2` on the feature weights. Deterministic; fit them on val pairs only."""
    feats = in_view_features(stats, width, floor_weight)
    x = np.concatenate([np.ones((len(stats), 1)), feats], axis=1)
    y = np.asarray(seen, np.float64)
    penalty = np.full(x.shape[1], float(l2))
    penalty[0] = 0.0
    w = np.zeros(x.shape[1])
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-(x @ w)))
        grad = x.T @ (p - y) + penalty * w
        hess = (x * (p * (1.0 - p))[:, None]).T @ x + np.diag(penalty)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    return tuple(float(v) for v in w)


def estimate_from_stats(stats: np.ndarray, cfg: FitConfig, width: int) -> GoalEstimate:
    """The estimate from `fit_batch`'s statistics: in view = the logistic model
    `cfg.in_view_weights` over `in_view_features` where there are weights, else the verified
    share of the goal image's `width` columns; confidence = rare agreements (up to
    `features_full`) x support (agreements up to `support_full`, or the score up to `score_full`)
    x (1 - how close the best other motion came) x the agreements' share among agreements and
    contradictions [x the agreeing share of the goal columns put in view ^ `explained_power`]
    [x in view ^ `in_view_power`]."""
    col = {name: stats[:, i] for i, name in enumerate(STATS)}
    n_in, n_con = col["inliers"], col["contradictions"]
    fix = n_in >= cfg.min_inliers
    ambiguity = col["second_score"] / np.maximum(col["score"], 1.0)
    if cfg.score_full > 0:
        support = np.clip(col["score"] / cfg.score_full, 0.0, 1.0)
    else:
        support = np.minimum(n_in / cfg.support_full, 1.0)
    conf = (
        np.minimum(col["rare_inliers"] / cfg.features_full, 1.0)
        * support
        * np.clip(1.0 - ambiguity, 0.0, 1.0)
        * n_in
        / np.maximum(n_in + n_con, 1.0)
    )
    if cfg.explained_power > 0:
        conf = conf * (n_in / np.maximum(col["in_view_columns"], 1.0)) ** cfg.explained_power
    if cfg.in_view_weights:
        w = cfg.in_view_weights
        z = np.full(len(stats), w[0])
        for k, x in enumerate(
            in_view_features(stats, width, cfg.floor_weight).T
        ):  # per pair, as in a batch of one
            z = z + w[k + 1] * x
        in_view = 1.0 / (1.0 + np.exp(-z))
    else:
        in_view = n_in / width
    if cfg.in_view_power > 0:
        conf = conf * in_view**cfg.in_view_power
    return GoalEstimate(
        in_view=in_view,
        bearing=np.where(fix, col["bearing"], 0.0),
        range=np.where(fix, col["range"], np.nan),
        confidence=np.where(fix, np.clip(conf, 0.0, 1.0), 0.0),
        heading=np.where(fix, col["heading"], 0.0),
    )
