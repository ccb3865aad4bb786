"""How often a goal image has look-alikes far from the goal, and what that does to a camera-only stop.

    python -m ignav.analysis.lookalike EPISODES.json.gz --out DIR [--runs EVAL_DIR ...]

Per episode, `ignav.sim.lookalike` compares the goal image with every grid view of its scene (a
colour descriptor per view) and asks whether a place at least `--far` m from the goal looks as
much like the goal image as the views a stop must accept (see that module for the definitions).
Writes into DIR:

- `lookalike.csv`: one row per episode;
- `lookalike.md`: the share of ambiguous episodes and the match precision per category, for goal
  images that are mostly one flat colour (`ignav.sim.views.blank_view`) and for the others, and,
  with `--runs` (`ignav.evaluate` folders on the same episodes), the runs' Success, premature and
  missed stops per match-precision band;
- `lookalike.png`: for a few episodes, the goal image, the best reference view and the closest
  view `--far` m or more away.

A scene's results are kept in `DIR/scenes/` as they finish, so an interrupted run resumes; DIR
remembers its settings and refuses a rerun with others.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ignav.errors import IgnavError, exit_on_error
from ignav.eval.episodes import load_eval_episodes
from ignav.eval.metrics import PREMATURE_STOP_MODES
from ignav.eval.tables import read_jsonl
from ignav.io import atomic_file
from ignav.sim.agent import HEADINGS
from ignav.sim.env import load_scene
from ignav.sim.lookalike import (
    LookalikeConfig,
    facing_distance,
    goal_lookalikes,
    render_scene_views,
)
from ignav.sim.views import BLANK_FRACTION, flat_fraction
from ignav.task import DIFFICULTIES, PATH_TYPES

PRECISION_BANDS = (0.1, 0.3, 0.6)  # upper edges of the match-precision bands of the runs table
FACING_BANDS = (0.75, 1.5, 3.0)  # upper edges (m) of the goal view's facing-distance bands
COLUMNS = (
    "episode_id", "scene_id", "path_type", "difficulty", "flat_fraction", "blank", "facing_m",
    "n_reference",
    "strict", "typical", "far_best", "far_best_geodesic", "far_best_dheading",
    "far_best_same_room", "far_strict", "far_typical", "far_typical_same_room", "near_typical",
    "match_precision", "ambiguous", "far_x", "far_y", "far_heading_deg", "ref_x", "ref_y",
)  # fmt: skip


def scene_rows(scene_id: str, episodes: list, cfg: LookalikeConfig) -> list[dict]:
    """The CSV rows of one scene's episodes (renders the scene's grid views once)."""
    scene, nav = load_scene(scene_id)
    views = render_scene_views(scene, nav, cfg)
    renderer = cfg.renderer(scene)
    rows = []
    for ep in episodes:
        rgb, depth = renderer.render_rgbd(*ep.goal_position, ep.goal_heading)
        g = goal_lookalikes(ep, scene, nav, views, cfg, goal_rgb=rgb)
        flat = flat_fraction(rgb)
        (p, k), (q, _) = g.best_index, g.strict_index
        rows.append(
            {
                "episode_id": ep.episode_id,
                "scene_id": ep.scene_id,
                "path_type": ep.path_type,
                "difficulty": ep.difficulty,
                "flat_fraction": round(flat, 4),
                "blank": flat >= BLANK_FRACTION,
                "facing_m": round(facing_distance(depth), 3),
                "n_reference": g.n_reference,
                "strict": round(g.strict, 3),
                "typical": round(g.typical, 3),
                "far_best": round(g.far_best, 3),
                "far_best_geodesic": round(g.far_best_geodesic, 3),
                "far_best_dheading": round(g.far_best_dheading, 1),
                "far_best_same_room": g.far_best_same_room,
                "far_strict": g.far_strict,
                "far_typical": g.far_typical,
                "far_typical_same_room": g.far_typical_same_room,
                "near_typical": g.near_typical,
                "match_precision": round(g.match_precision, 4),
                "ambiguous": g.ambiguous,
                "far_x": float(views.xy[p, 0]) if p >= 0 else math.nan,
                "far_y": float(views.xy[p, 1]) if p >= 0 else math.nan,
                "far_heading_deg": round(math.degrees(HEADINGS[k])) if k >= 0 else math.nan,
                "ref_x": float(views.xy[q, 0]) if q >= 0 else math.nan,
                "ref_y": float(views.xy[q, 1]) if q >= 0 else math.nan,
            }
        )
    return rows


def measure(
    episodes_path: Path, episodes: list, out: Path, cfg: LookalikeConfig, progress: bool = True
) -> list[dict]:
    """Every episode's row, computing the scenes `out`/scenes/ does not hold yet."""
    settings = {
        # what the episodes hold, not where the file is: a moved folder and file still resume
        "episodes": hashlib.blake2b(Path(episodes_path).read_bytes(), digest_size=16).hexdigest(),
        **_settings(cfg),
        "columns": list(COLUMNS),  # parts of another version of this table are not reused
    }
    legacy = {**settings, "episodes": str(Path(episodes_path).resolve())}  # settings.json before
    saved = out / "settings.json"
    if saved.exists() and json.loads(saved.read_text()) not in (settings, legacy):
        raise IgnavError(
            f"{out} holds look-alikes measured with other settings ({saved}); "
            "pass another --out or delete that folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    with atomic_file(saved) as tmp:
        tmp.write_text(json.dumps(settings, indent=1))
    by_scene: dict[str, list] = defaultdict(list)
    for ep in episodes:
        by_scene[ep.scene_id].append(ep)
    rows = []
    for scene_id in tqdm(sorted(by_scene), desc="look-alikes (scenes)", disable=not progress):
        part = out / "scenes" / f"{scene_id.replace('/', '_')}.json"
        if part.exists():
            rows += json.loads(part.read_text())
            continue
        got = scene_rows(scene_id, by_scene[scene_id], cfg)
        with atomic_file(part) as tmp:
            tmp.write_text(json.dumps(got))
        rows += got
    order = {ep.episode_id: i for i, ep in enumerate(episodes)}
    return sorted(rows, key=lambda r: order[r["episode_id"]])


def _settings(cfg: LookalikeConfig) -> dict:
    return {
        "spacing": cfg.spacing,
        "side": cfg.side,
        "far": cfg.far,
        "region": [cfg.region.radius, cfg.region.angle_deg],
        "camera": [cfg.image_size, cfg.hfov_deg, cfg.camera_height],
    }


def _pct(values) -> str:
    v = [float(x) for x in values]
    return f"{100 * np.mean(v):.1f}" if v else "–"


def _median(values) -> str:
    v = [float(x) for x in values if not math.isnan(float(x))]
    return f"{np.median(v):.2f}" if v else "–"


def band(value: float, edges: tuple[float, ...], unit: str = "") -> str:
    """The name of the band of `value` between consecutive `edges`: [lo, hi), the top one open."""
    i = sum(value >= e for e in edges)
    lo = "0" if i == 0 else f"{edges[i - 1]:g}"
    return f"≥ {lo}{unit}" if i == len(edges) else f"[{lo}, {edges[i]:g}){unit}"


def goal_groups(rows: list[dict]) -> list[tuple[str, object]]:
    """(name, predicate) of the episode groups both tables use: the goal image, then categories."""
    groups = [
        ("all", lambda r: True),
        ("blank goal image", lambda r: r["blank"]),
        ("not blank", lambda r: not r["blank"]),
    ]
    groups += [(f"facing {b}", lambda r, b=b: band(r["facing_m"], FACING_BANDS, " m") == b)
               for b in dict.fromkeys(band(e, FACING_BANDS, " m") for e in (0.0, *FACING_BANDS))]  # fmt: skip
    groups += [(f"{p} / {d}", lambda r, c=(p, d): (r["path_type"], r["difficulty"]) == c)
               for p in PATH_TYPES for d in DIFFICULTIES]  # fmt: skip
    return groups


def summary_table(rows: list[dict]) -> list[str]:
    """Markdown: overall, by blank goal image, by what the goal view faces, per category."""
    lines = [
        "| episodes | n | ambiguous (%) | look-alike places, median | "
        "of them in the goal's room, median | match precision, median | match precision < 0.5 (%) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, keep in goal_groups(rows):
        s = [r for r in rows if keep(r)]
        if not s:
            continue
        prec = [r["match_precision"] for r in s if not math.isnan(r["match_precision"])]
        lines.append(
            f"| {name} | {len(s)} | {_pct(r['ambiguous'] for r in s)} | "
            f"{_median(r['far_typical'] for r in s)} | "
            f"{_median(r['far_typical_same_room'] for r in s)} | {_median(prec)} | "
            f"{_pct(x < 0.5 for x in prec)} |"
        )
    return lines


def precision_band(value: float) -> str:
    """The runs table's band name of a match precision."""
    if math.isnan(value):
        return "no reference"
    name = band(value, PRECISION_BANDS)
    return f"[{PRECISION_BANDS[-1]:g}, 1]" if name.startswith("≥") else name


def _check_run(run: Path) -> Path:
    """The episodes.jsonl of an ignav.evaluate folder (IgnavError for another folder)."""
    path = Path(run) / "episodes.jsonl"
    if not path.exists():
        raise IgnavError(f"{run} is not an ignav.evaluate folder (no episodes.jsonl)")
    return path


def runs_table(rows: list[dict], runs: list[Path]) -> list[str]:
    """Markdown: the runs' outcomes per match-precision band and for ambiguous episodes."""
    by_id = {r["episode_id"]: r for r in rows}
    outcomes = []
    for run in runs:
        path = _check_run(run)
        for e in read_jsonl(path):
            if e["episode_id"] not in by_id:
                raise IgnavError(
                    f"{path} holds episode {e['episode_id']}, which the measured episode file "
                    "does not; pass the episodes that run was evaluated on"
                )
            outcomes.append((by_id[e["episode_id"]], e))
    lines = [
        f"Pooled over {len(runs)} run(s), {len(outcomes)} episode results.",
        "",
        "| episodes | results | Success (%) | premature stop (%) | missed stop (%) |",
        "|---|---|---|---|---|",
    ]
    bands = [precision_band(e) for e in (0.0, *PRECISION_BANDS)] + ["no reference"]
    groups = [(f"match precision {b}", lambda r, b=b: precision_band(r["match_precision"]) == b)
              for b in bands]  # fmt: skip
    groups += [
        ("ambiguous", lambda r: r["ambiguous"]),
        ("not ambiguous", lambda r: not r["ambiguous"]),
        *goal_groups(rows),
    ]
    for name, keep in groups:
        s = [e for r, e in outcomes if keep(r)]
        if not s:
            continue
        fail = [e.get("failure") or "" for e in s]
        lines.append(
            f"| {name} | {len(s)} | {_pct(e['success'] for e in s)} | "
            f"{_pct(f in PREMATURE_STOP_MODES for f in fail)} | "
            f"{_pct(f == 'missed_stop' for f in fail)} |"
        )
    return lines


def write_picture(
    rows: list[dict], episodes: dict, path: Path, cfg: LookalikeConfig, n: int
) -> None:
    """The goal image, the best reference view and the closest far view of up to n episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = [r for r in rows if r["ambiguous"]][:n]
    picks += [r for r in rows if not r["ambiguous"] and r["far_typical"] > 0][: n - len(picks)]
    if not picks:
        return
    fig, axes = plt.subplots(3, len(picks), figsize=(1.9 * len(picks), 6.2), squeeze=False)
    for j, r in enumerate(picks):
        ren = cfg.renderer(load_scene(r["scene_id"])[0])
        ep = episodes[r["episode_id"]]
        views = [
            ren.render(*ep.goal_position, ep.goal_heading),
            ren.render(r["ref_x"], r["ref_y"], ep.goal_heading),
            ren.render(r["far_x"], r["far_y"], math.radians(r["far_heading_deg"])),
        ]
        titles = [
            f"{r['path_type']} {r['difficulty']}",
            f"d {r['strict']:.1f}",
            f"d {r['far_best']:.1f}, {r['far_best_geodesic']:.1f} m, {r['far_best_dheading']:.0f}°",
        ]
        for i, (img, t) in enumerate(zip(views, titles, strict=True)):
            ax = axes[i, j]
            ax.imshow(img)
            ax.set_title(t, fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
    for i, name in enumerate(("goal image", "best reference", f"closest ≥{cfg.far:g} m")):
        axes[i, 0].set_ylabel(name, fontsize=8)
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)


OUT_FILES = {"settings.json", "scenes", "lookalike.csv", "lookalike.md", "lookalike.png"}


def _check_out(out: Path) -> None:
    """Refuse an --out that is a file or a folder holding anything but this tool's own results
    (and their temporary copies), before any work."""
    if out.exists() and not out.is_dir():
        raise IgnavError(f"--out {out} is a file; pass a folder")
    if not out.is_dir():
        return
    for entry in sorted(out.iterdir()):
        name = entry.name
        if name not in OUT_FILES and not any(name.startswith(f".{f}.tmp-") for f in OUT_FILES):
            raise IgnavError(
                f"--out {out} holds other files ({name}); pass a fresh folder, or one that holds "
                "only this tool's results"
            )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ignav.analysis.lookalike", description=__doc__)
    parser.add_argument("episodes", type=Path, help="an episode file (.json.gz)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--runs", type=Path, nargs="*", default=[], help="ignav.evaluate folders")
    parser.add_argument("--spacing", type=float, default=LookalikeConfig.spacing)
    parser.add_argument("--side", type=int, default=LookalikeConfig.side)
    parser.add_argument("--far", type=float, default=LookalikeConfig.far)
    parser.add_argument("--image-size", type=int, default=LookalikeConfig.image_size)
    parser.add_argument("--examples", type=int, default=8, help="episodes in lookalike.png")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    with exit_on_error():
        _check_out(args.out)
        cfg = LookalikeConfig(
            spacing=args.spacing, side=args.side, far=args.far, image_size=args.image_size
        )
        if args.examples < 0:
            raise IgnavError(f"--examples={args.examples}: give 0 or more episodes to draw")
        for run in args.runs:  # before any work: a bad folder is refused with nothing written
            _check_run(run)
        episodes = load_eval_episodes(args.episodes)
        rows = measure(args.episodes, episodes, args.out, cfg, progress=not args.no_progress)
        md = [
            f"# Look-alikes of {len(rows)} goal images ({args.episodes})",
            "",
            f"Grid {cfg.spacing:g} m x 12 headings, descriptor {cfg.side}x{cfg.side} colours, "
            f"look-alikes at least {cfg.far:g} m (geodesic) from the goal; reference views within "
            f"{cfg.region.radius:g} m facing the goal heading (`python -m ignav.analysis.lookalike`).",
            "",
            *summary_table(rows),
        ]
        if args.runs:  # the join may refuse a run of other episodes: before the tables are written
            md += ["", "## Runs", "", *runs_table(rows, args.runs)]
        with atomic_file(args.out / "lookalike.csv") as tmp, tmp.open("w") as f:
            f.write(",".join(COLUMNS) + "\n")
            for r in rows:
                f.write(",".join(str(r[c]) for c in COLUMNS) + "\n")
        with atomic_file(args.out / "lookalike.md") as tmp:
            tmp.write_text("\n".join(md) + "\n")
        by_id = {ep.episode_id: ep for ep in episodes}
        write_picture(rows, by_id, args.out / "lookalike.png", cfg, args.examples)
        print(f"wrote {args.out}/lookalike.{{csv,md,png}}")


if __name__ == "__main__":
    main()
