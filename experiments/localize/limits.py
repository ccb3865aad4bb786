"""What limits `localizer=geometric` within 10 degrees: its depth, or the two images themselves?

    python experiments/localize/limits.py   # writes experiments/localize/limits.{md,csv}, limits_misses.png

Three checks on the pairs sharing >= 25% of the goal view; no setting was chosen by them:

1. **Perfect depth.** The same fit and score, with each column's depth taken from the renderer
   (`Renderer.render_depth`, the row just above the horizon: it meets walls only, furniture stays
   below 0.9 m) in both images instead of the wall's top edge and the near-wall plane. A goal image
   that takes the localiser's near-wall path (fewer than `near_wall_columns` columns with a depth
   of its own) is described in `NEAR_BANDS` as that path describes it. The gap is what better
   depth could give at most.
2. **Aliases.** Does another place of the scene draw the goal image again, one that puts the goal
   more than 10 degrees off the true bearing from the view? Then the pair is one no method that
   reads the two images can answer for certain. Two starting places per pair: the goal pose
   turned 180 degrees about the centre of its room (GridHouse rooms are rectangles, so the turn
   maps the room's walls onto themselves), and the localiser's own answer. Each is refined by a
   grid search (x, y, heading; three levels down to 1 mm and 0.03 degrees, standable places only)
   of the rendered goal image against the real one. An alias is a place whose image differs from
   the goal image by at most `ALIAS_MAX` of 255 (mean absolute difference over all pixels and
   channels; the true pose refined the same way from a few centimetres off ends below 0.2).
3. **Where the other misses differ.** For the misses without an alias, the goal image against
   the image drawn at the answer's refined place: which goal columns differ, whether the view
   sees (at the same depth) the wall that the answer puts each of them on, and where in those
   columns the difference lies. Evidence the view holds against the answer, or not.

Sets: val (288 pairs), test (720) for checks 1-3; train scenes 40-69 (2,160) for the first.
Public names only; deterministic. About 11 minutes on one core (the alias search renders about
15,000 images for each sharing pair of val and test).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from tqdm import tqdm

from ignav.localize import build_localizer
from ignav.localize.geometric import BANDS, NEAR_BANDS, STATS, fit_batch
from ignav.localize.pairs import build_pairs
from ignav.localize.scoring import (
    bearing_error_deg,
    choose_confidence_threshold,
    right,
    shares_nothing,
)
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.visibility import bearing, overlap_seen
from ignav.utils.run_dirs import compose_app_config

HERE = Path(__file__).resolve().parent
SETS = {  # name: (split, overrides, views per goal, run the alias search)
    "val": ("val", [], 6, True),
    "test": ("test", [], 3, True),
    "train scenes 40-69": (
        "train",
        [
            "data.scenes.train.seed_start=40",
            "data.scenes.train.count=30",
            "data.episodes_per_category.train=4",
        ],
        3,
        False,
    ),
}
ALIAS_MAX = 0.5  # of 255: an alias draws the goal image again to within this
COLUMN_DIFFERS = 8.0  # of 255: a goal column differs from the one drawn at the answer
PANEL_ROWS = 8  # val misses shown in limits_misses.png
# the refinement's levels: (half width m, step m, half width deg, step deg)
LEVELS = ((0.2, 0.02, 4.0, 0.5), (0.02, 0.004, 0.5, 0.125), (0.004, 0.001, 0.125, 0.03125))


def image_difference(renderer, goal_rgb, pose) -> float:
    """Mean absolute difference (0-255) of the image drawn at `pose` and the goal image."""
    return float(np.abs(renderer.render(*pose).astype(np.int16) - goal_rgb).mean())


def refine(renderer, scene, goal_rgb, pose):
    """(pose, difference): the grid search's best place near `pose` for drawing the goal image."""
    best, err = tuple(pose), image_difference(renderer, goal_rgb, pose)
    ny, nx = scene.occupied.shape
    for half, step, half_deg, step_deg in LEVELS:
        x0, y0, h0 = best
        for dx in np.arange(-half, half + 1e-9, step):
            for dy in np.arange(-half, half + 1e-9, step):
                x, y = x0 + dx, y0 + dy
                i, j = math.floor(y / scene.cell), math.floor(x / scene.cell)
                if not (0 <= i < ny and 0 <= j < nx) or scene.occupied[i, j]:
                    continue
                for dh in np.arange(-half_deg, half_deg + 1e-9, step_deg):
                    q = (x, y, h0 + math.radians(dh))
                    e = image_difference(renderer, goal_rgb, q)
                    if e < err:
                        best, err = q, e
    return best, err


def starts(scene, stats_row, goal_pose, view_pose):
    """{name: pose}: the goal pose turned about its room's centre, and the localiser's answer."""
    out = {}
    gx, gy, gh = goal_pose
    r = scene.room_at(gx, gy)
    if r >= 0:
        room = scene.rooms[r]
        cx, cy = 0.5 * (room.x0 + room.x1) * scene.cell, 0.5 * (room.y0 + room.y1) * scene.cell
        out["turned"] = (2 * cx - gx, 2 * cy - gy, gh + math.pi)
    rng = stats_row[STATS.index("range")]
    if np.isfinite(rng) and rng > 0:
        b, h = stats_row[STATS.index("bearing")], stats_row[STATS.index("heading")]
        x, y, vh = view_pose
        out["answer"] = (x + rng * math.cos(vh + b), y + rng * math.sin(vh + b), vh + h)
    return out


def scene_renderer(cache, seed, cam):
    """(scene, renderer with the localiser's camera) of a scene seed, built once."""
    if seed not in cache:
        scene = load_scene(f"gridhouse/{seed}")[0]
        cache[seed] = (
            scene,
            Renderer(scene, cam.width, cam.height, cam.hfov_deg, cam.camera_height),
        )
    return cache[seed]


def wall_row(cam) -> int:
    """The image row just above the horizon: its rays meet walls only (furniture stays below
    0.9 m), so the renderer's depth there is each column's wall depth."""
    return cam.height // 2 - 1


def perfect_depth_stats(loc, pairs, stats):
    """`fit_batch`'s statistics of every pair with the renderer's per-column wall depth (`stats`:
    the localiser's own, whose `goal_columns` say which goal images take the near-wall path)."""
    cfg, cam = loc.config, loc.camera
    row = wall_row(cam)
    own = stats[:, STATS.index("goal_columns")]
    cache, goals, views = {}, [], []
    for b in range(len(pairs)):
        _, ren = scene_renderer(cache, int(pairs.scene_seed[b]), cam)
        depths = []
        for pose in (pairs.goal_pose[b], pairs.pose[b]):
            d = ren.render_depth(*pose)[row].astype(np.float64)
            d[~np.isfinite(d)] = np.nan
            depths.append(d)
        bands = np.asarray(BANDS if own[b] >= cfg.near_wall_columns else NEAR_BANDS, np.float64)
        goals.append(loc.describe(pairs.goal_rgb[b], depths[0], bands))
        views.append(loc.describe(pairs.rgb[b], depths[1], bands))
    return fit_batch(goals, views, cam, cfg)


def where_they_differ(ren, cam, goal_rgb, place, view_pose):
    """Where the goal image and the image drawn at `place` differ, and whether the view sees it:
    (goal columns differing by more than `COLUMN_DIFFERS` of 255 on average, how many of them
    show a wall the view sees at the same depth (within 10% + 0.1 m), and the difference of
    those columns summed over the rows above the descriptor's bands (ceiling, upper wall),
    inside them, and below them (lower wall, floor, furniture)), and the image drawn there."""
    rgb, depth = ren.render_rgbd(*place)
    row = wall_row(cam)
    col_diff = np.abs(rgb.astype(np.int16) - goal_rgb).mean(axis=2)  # [H, W]
    differ = np.flatnonzero(col_diff.mean(axis=0) > COLUMN_DIFFERS)
    x, y, h = view_pose
    vdepth = ren.render_depth(x, y, h)[row]
    angles = cam.column_angles()
    hz, z_lo, z_hi = 0.5 * cam.height, BANDS[0][0], BANDS[-1][1]
    seen, parts = 0, np.zeros(3)
    for k in differ:
        t = float(depth[row, k])
        if not np.isfinite(t):
            continue
        a = place[2] + angles[k]
        px = place[0] + t / math.cos(angles[k]) * math.cos(a) - x
        py = place[1] + t / math.cos(angles[k]) * math.sin(a) - y
        fwd, left = px * math.cos(h) + py * math.sin(h), -px * math.sin(h) + py * math.cos(h)
        if fwd < 0.3:
            continue
        j = math.floor(0.5 * cam.width - 0.5 - cam.focal * left / fwd + 0.5)
        if not (0 <= j < cam.width and abs(vdepth[j] - fwd) < 0.1 * fwd + 0.1):
            continue
        seen += 1
        q = cam.focal / t
        r_top = min(max(math.ceil(hz - 0.5 + (cam.camera_height - z_hi) * q), 0), cam.height)
        r_low = min(
            max(math.floor(hz - 0.5 + (cam.camera_height - z_lo) * q) + 1, r_top), cam.height
        )
        parts += (
            col_diff[:r_top, k].sum(),
            col_diff[r_top:r_low, k].sum(),
            col_diff[r_low:, k].sum(),
        )
    return len(differ), seen, parts, rgb


def alias_search(loc, pairs, stats, name):
    """Per sharing pair: ({start: (difference, bearing off the truth in degrees)},
    `where_they_differ` at the answer's refined place (None: no answer), and that image)."""
    out, cache = {}, {}
    shared = np.flatnonzero(overlap_seen(pairs.truth["overlap"]))
    for b in tqdm(shared, desc=f"{name} aliases"):
        scene, ren = scene_renderer(cache, int(pairs.scene_seed[b]), loc.camera)
        x, y, h = pairs.pose[b]
        true_b = pairs.truth["bearing"][b]
        found, where, drawn = {}, None, None
        for start, pose in starts(scene, stats[b], pairs.goal_pose[b], pairs.pose[b]).items():
            q, diff = refine(ren, scene, pairs.goal_rgb[b], pose)
            off = bearing(x, y, h, q[0], q[1]) - true_b
            found[start] = (diff, abs(math.degrees(math.atan2(math.sin(off), math.cos(off)))))
            if start == "answer":
                *where, drawn = where_they_differ(
                    ren, loc.camera, pairs.goal_rgb[b], q, pairs.pose[b]
                )
        out[int(b)] = (found, where, drawn)
    return out


def save_panel(pairs, found, rows) -> None:
    """`limits_misses.png`: per miss, the goal image, the image drawn at the answer's refined
    place, their largest channel difference, and the view."""
    tiles = []
    for b in rows:
        drawn = found[int(b)][2]
        if drawn is None:
            continue
        diff = np.abs(drawn.astype(np.int16) - pairs.goal_rgb[b]).max(axis=2).astype(np.uint8)
        tiles.append(
            np.concatenate(
                [pairs.goal_rgb[b], drawn, np.repeat(diff[..., None], 3, 2), pairs.rgb[b]], 1
            )
        )
    if tiles:
        imageio.imwrite(HERE / "limits_misses.png", np.concatenate(tiles, 0))


def is_alias(found) -> bool:
    return any(d <= ALIAS_MAX and off > 10.0 for d, off in found.values())


def pct(mask) -> str:
    return f"{100 * np.mean(mask):.1f}%" if np.size(mask) else "–"


def main() -> None:
    loc = build_localizer("geometric")
    near_cols = loc.config.near_wall_columns
    depth_rows, conf_rows, alias_rows, where_rows, csv_rows = [], [], [], [], []
    thresholds = []
    for name, (split, overrides, views, aliases) in SETS.items():
        pairs = build_pairs(
            compose_app_config("localize", ["progress=false", *overrides]), split, views
        )
        stats = loc.statistics(pairs.goal_rgb, pairs.rgb)
        shared = overlap_seen(pairs.truth["overlap"])
        est, est_p = loc.scores(stats), loc.scores(perfect_depth_stats(loc, pairs, stats))
        err, err_p = bearing_error_deg(est, pairs.truth), bearing_error_deg(est_p, pairs.truth)
        if name == "val":  # the confidence thresholds, chosen here as the analysis chooses them
            thresholds = [choose_confidence_threshold(e, pairs.truth) for e in (est, est_p)]
        nothing = shares_nothing(pairs.truth["overlap"])
        confident = []
        for e, t in zip((est, est_p), thresholds, strict=True):
            c = e.confidence >= t
            ok = right(e, pairs.truth)
            confident.append(
                f"{t:.2f}: {pct(c[shared])} at {pct(ok[shared & c])}, {pct(c[nothing])}"
            )
        conf_rows.append((name, int(shared.sum()), int(nothing.sum()), *confident))
        near = stats[:, STATS.index("goal_columns")] < near_cols
        blank = pairs.truth["blank_goal"].astype(bool)
        for label, m in (
            ("all", shared),
            ("goal image with a wall edge", shared & ~near),
            ("goal image facing a near wall", shared & near),
            ("blank goal image", shared & blank),
        ):
            depth_rows.append(
                (name, label, int(m.sum()), pct(err[m] <= 10), pct(err_p[m] <= 10),
                 f"{err[m].mean():.1f}°", f"{err_p[m].mean():.1f}°")
            )  # fmt: skip
        found = alias_search(loc, pairs, stats, name) if aliases else {}
        if aliases:
            idx = np.flatnonzero(shared)
            al = np.array([is_alias(found[int(b)][0]) for b in idx])
            miss = err[idx] > 10
            ok = ~al
            alias_rows.append(
                (name, len(idx), int(al.sum()), int(miss.sum()), int((miss & al).sum()),
                 int((miss & al & blank[idx]).sum()), int((miss & al & near[idx]).sum()),
                 pct(err[idx] <= 10), pct(err[idx][ok] <= 10), pct(err_p[idx][ok] <= 10),
                 int(ok.sum()))
            )  # fmt: skip
            # the misses without an alias: does the view see where the answer's image differs?
            other = [found[int(b)][1] for b in idx[miss & ~al] if found[int(b)][1] is not None]
            n_differ = np.array([w[0] for w in other])
            share = np.array([w[1] / w[0] for w in other if w[0]])
            parts = np.sum([w[2] for w in other], axis=0)
            where_rows.append(
                (name, int((miss & ~al).sum()), f"{np.median(n_differ):.0f}",
                 f"{np.median(share):.0%}", f"{int((share >= 0.25).sum())} of {len(share)}",
                 *(f"{v / parts.sum():.0%}" for v in parts))
            )  # fmt: skip
            if name == "val":
                save_panel(pairs, found, idx[miss & ~al][:PANEL_ROWS])
        for b in np.flatnonzero(shared):
            f = found.get(int(b), ({}, None, None))[0]
            csv_rows.append(
                {
                    "set": name,
                    "pair": int(b),
                    "near_wall_path": bool(near[b]),
                    "blank_goal": bool(blank[b]),
                    "bearing_error_deg": round(float(err[b]), 3),
                    "perfect_depth_bearing_error_deg": round(float(err_p[b]), 3),
                    **{
                        f"{k}_difference": round(f[k][0], 3) if k in f else ""
                        for k in ("turned", "answer")
                    },
                    **{
                        f"{k}_bearing_off_deg": round(f[k][1], 2) if k in f else ""
                        for k in ("turned", "answer")
                    },
                    "alias": is_alias(f) if f else "",
                }
            )
    with open(HERE / "limits.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(csv_rows[0]))
        w.writeheader()
        w.writerows(csv_rows)
    lines = [
        "# What limits the geometric localiser within 10°",
        "",
        "`python experiments/localize/limits.py`; pairs sharing >= 25% of the goal view; the",
        "default `localizer=geometric`. Per-pair rows: `limits.csv`.",
        "",
        "## 1. The same fit on the renderer's depth",
        "",
        "| set | goal images | n | within 10° | with the renderer's depth | mean error | with the renderer's depth |",
        "|---|---|---|---|---|---|---|",
        *("| " + " | ".join(map(str, r)) + " |" for r in depth_rows),
        "",
        "The confident answers (threshold chosen on val for each depth: the smallest with >= 95%",
        "right on the sharing pairs and <= 1% false alarms): threshold: coverage of the sharing",
        "pairs at the share right, false alarms on the pairs sharing nothing.",
        "",
        "| set | sharing pairs | sharing nothing | the localiser's depth | the renderer's depth |",
        "|---|---|---|---|---|",
        *("| " + " | ".join(map(str, r)) + " |" for r in conf_rows),
        "",
        f"## 2. Aliases: another place draws the goal image again (to {ALIAS_MAX} of 255)",
        "",
        "| set | sharing pairs | with an alias | misses (> 10°) | misses that are aliases | of them blank | of them near-wall path | within 10° | within 10° without the aliased pairs | the same, the renderer's depth | n |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *("| " + " | ".join(map(str, r)) + " |" for r in alias_rows),
        "",
        "## 3. The other misses: does the view see where the answer's image differs?",
        "",
        "The goal image against the image drawn at the answer's refined place (misses without an",
        f"alias): goal columns differing by more than {COLUMN_DIFFERS:g} of 255 on average, the share of",
        "them showing a wall the view sees at the same depth, and where in those columns the",
        "difference lies (rows above the descriptor's bands, inside them, below them).",
        "",
        "`limits_misses.png`: the first val misses of this table (goal image, the image drawn at",
        "the answer's refined place, their largest channel difference, the view).",
        "",
        "| set | misses | differing columns (median) | seen by the view (median share) | pairs whose view sees >= 25% of them | above the bands | in the bands | below the bands |",
        "|---|---|---|---|---|---|---|---|",
        *("| " + " | ".join(map(str, r)) + " |" for r in where_rows),
        "",
    ]
    (HERE / "limits.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
