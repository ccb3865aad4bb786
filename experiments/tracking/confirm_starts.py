"""Do fixes that agree over time pick out the right ones? Tracker settings replayed along the walks
of recorded tracker runs (issue 35's temporal confirmation).

    python experiments/tracking/confirm_starts.py RUN [RUN ...] [--out OUT.md]

Each RUN (an `ignav.evaluate` folder) is stepped again through its recorded actions
(`ignav.results.replay`); the geometric localiser answers every view, and the simulator's goal
position in the agent's frame is kept beside it. The answers are then fed, with the same actions
and bumps, to a tracker of each setting below (`ignav.localize.tracker.replay`: the walk stays the
recorded one, only the tracker changes). A track start, or a replacement, is right when the new
track lies within the outlier gate of the true goal (0.75 m + 25% of its distance). Also: for the
default tracker, how often a gated-out strong fix was right while the track it was gated against
was wrong.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ignav.localize import build_localizer
from ignav.localize.base import GoalEstimate
from ignav.localize.tracker import GoalTracker, TrackerConfig, replay
from ignav.results import load_eval_run
from ignav.results import replay as replay_run
from ignav.task import MOVE_FORWARD

SETTINGS = {
    "default": TrackerConfig(),
    "weak_confidence=0.1": TrackerConfig(weak_confidence=0.1),
    "weak_confidence=0.05": TrackerConfig(weak_confidence=0.05),
    "reacquire": TrackerConfig(reacquire=True),
}


def walk(run_dir) -> dict:
    """Per step of every episode: the localiser's answer, the action, the bump, the truth."""
    localizer = build_localizer("geometric")
    rows, last = [], {}

    def hook(rec, t, obs, env):
        e = localizer.estimate(obs["goal_rgb"][None], obs["rgb"][None])
        s, ep = env.state, env.episode
        dx, dy = ep.goal_position[0] - s.x, ep.goal_position[1] - s.y
        c, sn = math.cos(s.heading), math.sin(s.heading)
        if t > 0:  # the previous forward step was blocked when the view did not change
            rows[-1]["bumped"] = rows[-1]["action"] == MOVE_FORWARD and np.array_equal(
                last["rgb"], obs["rgb"]
            )
        last["rgb"] = obs["rgb"]
        rows.append(
            {
                "episode": rec["episode_id"],
                "action": rec["actions"][t],
                "bumped": False,
                **{f: float(getattr(e, f)[0]) for f in GoalEstimate.__dataclass_fields__},
                "tx": dx * c + dy * sn,
                "ty": -dx * sn + dy * c,
            }
        )

    replay_run(load_eval_run(run_dir), hook)
    names = {e: i for i, e in enumerate(dict.fromkeys(r["episode"] for r in rows))}
    out = {k: np.array([r[k] for r in rows]) for k in rows[0] if k != "episode"}
    out["episode_index"] = np.array([names[r["episode"]] for r in rows])
    return out


def starts(w: dict, config: TrackerConfig) -> dict:
    """Track starts (and replacements) by the kind of fix that made them, and how many were right."""
    est = GoalEstimate(**{f: w[f] for f in GoalEstimate.__dataclass_fields__})
    g = replay(est, w["episode_index"], w["action"], w["bumped"], config)
    tracked = g.confidence > 0
    same_episode = np.r_[False, w["episode_index"][1:] == w["episode_index"][:-1]]
    before = np.r_[False, tracked[:-1]] & same_episode
    gx, gy = g.range * np.cos(g.bearing), g.range * np.sin(g.bearing)
    jump = np.r_[0.0, np.hypot(np.diff(gx), np.diff(gy))] > 0.75  # a replacement moves the track
    new = tracked & (~before | (jump & (g.confidence == 1.0)))
    truth = np.hypot(w["tx"], w["ty"])
    right = np.hypot(gx - w["tx"], gy - w["ty"]) <= 0.75 + 0.25 * truth
    strong = w["confidence"] >= config.min_confidence
    return {
        "strong": (int((new & strong).sum()), int((new & strong & right).sum())),
        "weak": (int((new & ~strong).sum()), int((new & ~strong & right).sum())),
    }


def gated_out(w: dict) -> tuple[int, int, int]:
    """Default tracker: strong fixes gated out; of those, right fixes; right fix, wrong track."""
    tracker, n, fix_right, both = GoalTracker(1), 0, 0, 0
    est = GoalEstimate(**{f: w[f] for f in GoalEstimate.__dataclass_fields__})
    for i in range(len(w["action"])):
        if i == 0 or w["episode_index"][i] != w["episode_index"][i - 1]:
            tracker.reset()
        else:
            tracker.move([w["action"][i - 1]], [w["bumped"][i - 1]])
        had, xy = bool(tracker.tracked[0]), tracker.xy[0].copy()
        took = bool(tracker.update(est.take([i]))[0])
        r = w["range"][i]
        if had and not took and w["confidence"][i] >= tracker.config.min_confidence and r == r:
            q = np.array([r * math.cos(w["bearing"][i]), r * math.sin(w["bearing"][i])])
            t = np.array([w["tx"][i], w["ty"][i]])
            gate = 0.75 + 0.25 * float(np.hypot(*t))
            ok, wrong = np.hypot(*(q - t)) <= gate, np.hypot(*(xy - t)) > gate
            n, fix_right, both = n + 1, fix_right + ok, both + (ok and wrong)
    return n, int(fix_right), int(both)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--out")
    args = parser.parse_args()
    walks = [walk(r) for r in args.runs]
    lines = [
        f"# Track starts along {len(walks)} recorded walks ({', '.join(args.runs)})",
        "",
        "| tracker | starts by a strong fix (right) | starts by agreeing weak fixes (right) |",
        "|---|---|---|",
    ]
    for name, config in SETTINGS.items():
        got = [starts(w, config) for w in walks]
        s = [sum(g["strong"][k] for g in got) for k in (0, 1)]
        k = [sum(g["weak"][j] for g in got) for j in (0, 1)]
        pct = lambda a: f"{a[0]} ({a[1] / a[0]:.0%})" if a[0] else "0"  # noqa: E731
        lines.append(f"| {name} | {pct(s)} | {pct(k)} |")
    n, fix_right, both = (sum(x) for x in zip(*(gated_out(w) for w in walks), strict=True))
    lines += [
        "",
        f"Default tracker: {n} strong fixes gated out as outliers; {fix_right} of them right, "
        f"{both} right while the track they were gated against was wrong.",
    ]
    text = "\n".join(lines) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
