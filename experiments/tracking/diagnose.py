"""Which part of a camera-only tracker run failed: the fix rate along the walk, the tracker's error,
and the stops (issue 35's replay figures).

    python experiments/tracking/diagnose.py [LABEL=]RUN [[LABEL=]RUN ...] --out OUT_PREFIX

RUN is an `ignav.evaluate` folder of an agent with a goal tracker (`eval.goal_source=tracker` or
`eval.stop=tracking`, default `eval.tracking` settings). Each episode is stepped again through its
recorded actions (`ignav.results.replay`); beside it a tracker of the same settings takes the same
views, so its state at every step is the agent's (the localiser is deterministic). Per step it keeps
whether a fix counted (confidence >= min_confidence), whether the tracker took a fix in (a counted
fix inside the gate, or with `weak_confidence` set a confirmed weak one), whether the goal image's content was in view (`goal_overlap` >= 0.25) and the
tracked goal's error against the simulator's goal position in the agent's frame. Per episode: the
error at the last step (the STOP, where it stopped) and the failure class the run recorded.

Writes OUT_PREFIX.md (tables), OUT_PREFIX.csv (one row per run and step bucket) and OUT_PREFIX.png
(fix rate and tracking error along the walk).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from collections import Counter
from pathlib import Path

import numpy as np

from ignav.agent.agent import Tracking
from ignav.localize import build_localizer
from ignav.localize.tracker import GoalTracker, TrackerConfig
from ignav.results import load_eval_run, replay

BUCKETS = (0, 10, 20, 40, 60, 100, 200)  # step index buckets along the walk
SHARED = 0.25  # goal_overlap from which the goal's content counts as in view


def trace(run_dir) -> tuple[list[dict], list[dict]]:
    """Per-step rows and per-episode rows of one evaluation run."""
    run = load_eval_run(run_dir)
    settings = dict((run.config.get("eval") or {}).get("tracking") or {})
    config = TrackerConfig.from_settings(settings)
    steps, episodes = [], []
    state = {}

    def hook(rec, t, obs, env):
        if t == 0:
            tracking = Tracking(
                build_localizer(str(settings.get("localizer", "geometric"))),
                GoalTracker(0, config),
                float(settings.get("radius", 0.75)),
                int(settings.get("confirmed_within", 8)),
            )
            tracking.reset([0], [obs["goal_rgb"]])
            state.update(tracking=tracking)
        tracking = state["tracking"]
        est = tracking.observe([obs["rgb"]], [0])
        s, ep = env.state, env.episode
        dx, dy = ep.goal_position[0] - s.x, ep.goal_position[1] - s.y
        c, sn = math.cos(s.heading), math.sin(s.heading)
        truth = np.array([dx * c + dy * sn, -dx * sn + dy * c])
        tracked = bool(tracking.tracker.tracked[0])
        taken = tracked and int(tracking.tracker.since_fix[0]) == 0
        err = float(np.hypot(*(tracking.tracker.xy[0] - truth))) if tracked else math.nan
        row = {
            "episode": rec["episode_id"],
            "t": t,
            "fix": bool(est.confidence[0] >= config.min_confidence),
            "taken": taken,
            "shared": bool(env.sensor("goal_overlap") >= SHARED),
            "tracked": tracked,
            "error_m": err,
            "distance_m": float(math.hypot(dx, dy)),
        }
        steps.append(row)
        state["last"] = row
        tracking.took([0], [rec["actions"][t]], [obs["rgb"]])

    def end(rec):
        last = state.get("last") or {}
        episodes.append(
            {
                "episode": rec["episode_id"],
                "success": bool(rec["success"]),
                "called_stop": bool(rec["called_stop"]),
                "failure": rec.get("failure") or ("success" if rec["success"] else "other"),
                "tracked_at_end": bool(last.get("tracked")),
                "error_at_end_m": last.get("error_m", math.nan),
                "min_distance_m": float(rec["min_distance_to_goal"]),
            }
        )

    records = replay(run, hook)
    # replay steps the episodes in order; split the step rows by episode to close each one
    by_episode = {}
    for row in steps:
        by_episode.setdefault(row["episode"], []).append(row)
    for rec in records:
        state["last"] = (by_episode.get(rec["episode_id"]) or [{}])[-1]
        end(rec)
    return steps, episodes


def bucket_rows(name: str, steps: list[dict]) -> list[dict]:
    out = []
    for lo, hi in itertools.pairwise(BUCKETS):
        sel = [r for r in steps if lo <= r["t"] < hi]
        if not sel:
            continue
        shared = [r for r in sel if r["shared"]]
        errs = [r["error_m"] for r in sel if r["tracked"]]
        out.append(
            {
                "run": name,
                "steps": f"{lo}-{hi - 1}",
                "n_steps": len(sel),
                "fix_rate": np.mean([r["fix"] for r in sel]),
                "fix_rate_when_shared": np.mean([r["fix"] for r in shared]) if shared else math.nan,
                "taken_rate_when_shared": (
                    np.mean([r["taken"] for r in shared]) if shared else math.nan
                ),
                "shared_rate": np.mean([r["shared"] for r in sel]),
                "tracked_rate": np.mean([r["tracked"] for r in sel]),
                "median_error_m": float(np.median(errs)) if errs else math.nan,
            }
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    rows, lines = [], ["# Camera-only tracker runs: where they fail", ""]
    plots = {}
    for arg in args.runs:
        name, run_dir = arg.split("=", 1) if "=" in arg else (Path(arg).name, arg)
        steps, episodes = trace(run_dir)
        b = bucket_rows(name, steps)
        rows += b
        plots[name] = b
        n = len(episodes)
        fail = Counter(e["failure"] for e in episodes)
        stops = [e for e in episodes if e["called_stop"]]
        wrong = [e for e in stops if not e["success"]]
        err_stop = [e["error_at_end_m"] for e in stops if e["tracked_at_end"]]
        reached = [e for e in episodes if not e["success"] and e["min_distance_m"] < 1.0]
        lines += [
            f"## {name} ({n} episodes)",
            "",
            f"- success {sum(e['success'] for e in episodes)} / {n}; failures: "
            + ", ".join(f"{k} {v}" for k, v in sorted(fail.items()) if k != "success"),
            f"- STOPs {len(stops)}: {len(wrong)} premature or wrong (failed), "
            f"{len(stops) - len(wrong)} right; tracked at the STOP {len(err_stop)}, tracker "
            f"error there median {np.median(err_stop) if err_stop else math.nan:.2f} m",
            f"- failed episodes that came within 1 m of the goal (a missed stop): {len(reached)}",
            f"- steps with a fix {np.mean([r['fix'] for r in steps]):.1%}; with the goal's content "
            f"in view {np.mean([r['shared'] for r in steps]):.1%}, and of those with a fix "
            f"{np.mean([r['fix'] for r in steps if r['shared']] or [math.nan]):.1%}; fixes "
            f"taken in {np.mean([r['taken'] for r in steps]):.1%} of steps, "
            f"{np.mean([r['taken'] for r in steps if r['shared']] or [math.nan]):.1%} with the "
            "content in view",
            "",
            "| steps | n | fix rate | fix rate, content in view | taken, content in view | "
            "content in view | tracked | median tracker error (m) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in b:
            lines.append(
                f"| {r['steps']} | {r['n_steps']} | {r['fix_rate']:.1%} | "
                f"{r['fix_rate_when_shared']:.1%} | {r['taken_rate_when_shared']:.1%} | "
                f"{r['shared_rate']:.1%} | "
                f"{r['tracked_rate']:.1%} | {r['median_error_m']:.2f} |"
            )
        lines.append("")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for name, b in plots.items():
        x = range(len(b))
        axes[0].plot(x, [r["fix_rate_when_shared"] for r in b], marker="o", label=name)
        axes[1].plot(x, [r["median_error_m"] for r in b], marker="o", label=name)
    for ax, title in zip(axes, ("fix rate, goal content in view", "median tracker error (m)")):
        ax.set_xticks(
            range(len(BUCKETS) - 1), [f"{a}-{c - 1}" for a, c in itertools.pairwise(BUCKETS)]
        )
        ax.set_xlabel("step")
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=100)
    print(out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
