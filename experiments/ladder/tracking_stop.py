"""A stop that tracks the goal once it has seen it, replayed exactly: how precise a camera's estimate
of where the goal stands must be for the STOP to reach issue 11's bar (issues 10 and 11).

    python experiments/ladder/tracking_stop.py trace RUN EPISODES OUT.npz
    python experiments/ladder/tracking_stop.py table VAL.npz TEST.npz OUT_PREFIX [ONLINE_RUN]

`trace` re-simulates every episode of RUN (an `ignav.evaluate` folder) from its recorded actions and
keeps, per step, the agent's pose, whether a STOP would succeed there, and whether the goal image's
content is in view (`goal_overlap`'s bit, `ignav.sim.visibility.overlap_seen`). RUN is r4o run with
`eval.stop=prob eval.stop_prob=0.9999999`: it (almost) never stops, so it walks to the step limit.
The re-simulated final distance must equal the recorded one.

The replay is exact. Every oracle stop, and the rules here, sample the moves as that run does (top-k
among the moves, each episode with its own generator), so until a rule's first STOP its trajectory
is the recorded one. A STOP at step t succeeds exactly when a STOP would succeed there. A rule that
never fires fails, as its own rollout would: it walks to the same step limit. (An episode that the
run itself ended by a STOP is counted apart: `run_stops` in the table.)

`table` replays, on both splits:
- `seen`: STOP where a STOP would succeed, once the goal's content has been in view: the rule of
  `eval.stop=oracle_seen`. With ONLINE_RUN (that rule's online test run) each episode's outcome and
  STOP step are checked against it.
- `tracking`: whenever the goal's content is in view, the camera measures where the goal stands in
  its own frame, with errors: its bearing plus N(0, sigma_b), its range times exp(N(0, sigma_r)).
  Perfect odometry puts every measurement in one frame, and they are averaged, weighted by 1 /
  range^2 (a far view's bearing error moves the estimate further). The rule STOPs once that
  estimate lies within R of the agent. R is chosen on val for each error level, among RADII; five
  error draws are averaged. A 95% percentile bootstrap CI over episodes is given for that mean.
  The errors are drawn afresh for every view (`step`: independent, so averaging shrinks them) or
  once per episode (`episode`: one bias for all its views, which averaging cannot remove). A real
  estimator's errors lie between: consecutive views are alike.

Tables: OUT_PREFIX.md and OUT_PREFIX.csv.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

from ignav.errors import IgnavError
from ignav.eval.episodes import load_eval_episodes
from ignav.eval.metrics import bootstrap_ci
from ignav.io import atomic_file
from ignav.results import episodes as run_episodes
from ignav.results import replay as replay_run
from ignav.sim.step_inputs import env_overlap
from ignav.sim.visibility import overlap_seen
from ignav.task import STOP

BEARING_DEG = (0, 5, 10, 20, 30, 40)  # sigma_b; a Gaussian's mean absolute error is 0.80 sigma
RANGE_LOG = (0.0, 0.25)  # sigma_r
RADII = (0.25, 0.5, 0.75, 1.0)  # R, chosen on val
DRAWS = 5


def trace(run: str, episodes: str, out: str) -> None:
    rows: dict[str, list] = {k: [] for k in ("ep", "x", "y", "heading", "would", "seen")}
    done, total = [0], len(run_episodes(run))

    def hook(rec, t, obs, env):
        s = env.state
        rows["ep"].append(done[0])
        rows["x"].append(s.x)
        rows["y"].append(s.y)
        rows["heading"].append(s.heading)
        rows["would"].append(env.stop_would_succeed)
        rows["seen"].append(bool(overlap_seen(env_overlap(env))))
        if t == len(rec["actions"]) - 1:
            if done[0] % 20 == 0:
                print(f"{done[0] + 1}/{total} episodes", flush=True)
            done[0] += 1

    # ignav.results.replay: the run's env and episodes; refuses a run whose final distances differ
    records = replay_run(run, hook, episodes_file=episodes)
    by_id = {ep.episode_id: ep for ep in load_eval_episodes(episodes)}
    with atomic_file(Path(out)) as tmp, open(tmp, "wb") as f:
        np.savez(
            f, **{k: np.array(v) for k, v in rows.items()},
            goal=np.array([by_id[r["episode_id"]].goal_position for r in records], np.float64),
            path_type=np.array([r["path_type"] for r in records]),
            run_stop=np.array([r["actions"][-1] == STOP for r in records]),
            episode_id=np.array([rec["episode_id"] for rec in records]),
        )  # fmt: skip


def _episodes(data) -> list[np.ndarray]:
    ep = data["ep"]
    bounds = np.flatnonzero(np.diff(ep)) + 1  # rows are in episode, then step order
    return np.split(np.arange(len(ep)), bounds)


def replay(fire: np.ndarray, would: np.ndarray) -> tuple[int, int]:
    """(outcome 1/0, the step of the first STOP or -1) of "STOP where `fire` first holds"."""
    hits = np.flatnonzero(fire)
    if not len(hits):
        return 0, -1
    return int(would[hits[0]]), int(hits[0])


def tracking_fire(d: dict, rows, sigma_b, sigma_r, radius, rng, kind="step") -> np.ndarray:
    """bool [t]: where the tracked estimate of the goal lies within `radius` of the agent; the
    errors are drawn per view (`kind="step"`) or once for the episode (`"episode"`)."""
    x, y, h, seen = d["x"][rows], d["y"][rows], d["heading"][rows], d["seen"][rows]
    gx, gy = d["goal"][d["ep"][rows[0]]]
    rng_true = np.hypot(gx - x, gy - y)
    bearing = np.arctan2(gy - y, gx - x) - h
    n = len(rows) if kind == "step" else 1
    b = bearing + rng.normal(0, math.radians(sigma_b), n)
    r = rng_true * np.exp(rng.normal(0, sigma_r, n))
    ex, ey = x + r * np.cos(h + b), y + r * np.sin(h + b)  # each step's measurement, world frame
    w = np.where(seen, 1 / np.maximum(rng_true, 0.5) ** 2, 0.0)
    cw = np.cumsum(w)
    with np.errstate(invalid="ignore", divide="ignore"):
        mx, my = np.cumsum(w * ex) / cw, np.cumsum(w * ey) / cw
    return (cw > 0) & (np.hypot(mx - x, my - y) < radius)


def tracking_outcomes(d: dict, episodes, sigma_b, sigma_r, kind, radius) -> np.ndarray:
    """Per episode: the tracking stop's success, averaged over DRAWS error draws."""
    draws = []
    for k in range(DRAWS):
        rng = np.random.default_rng([k, int(sigma_b), int(100 * sigma_r), kind == "episode"])
        draws.append([replay(tracking_fire(d, r, sigma_b, sigma_r, radius, rng, kind),
                             d["would"][r])[0] for r in episodes])  # fmt: skip
    return np.mean(draws, axis=0)


def _rate(outcomes: np.ndarray) -> tuple[float, float, float]:
    lo, hi = bootstrap_ci(list(outcomes))
    return float(outcomes.mean()), lo, hi


def table(val: str, test: str, out: str, online: str | None = None) -> None:
    splits = {"val": dict(np.load(val)), "test": dict(np.load(test))}
    eps = {k: _episodes(d) for k, d in splits.items()}
    records = []
    for name, d in splits.items():
        got = [
            replay((np.cumsum(d["seen"][r]) > 0) & d["would"][r], d["would"][r]) for r in eps[name]
        ]
        ok = np.array([g[0] for g in got], float)
        records.append({"split": name, "rule": "seen (eval.stop=oracle_seen)", "errors": "none",
                        "sigma_b_deg": "",
                        "sigma_r": "", "radius": "", "success": _rate(ok),
                        "run_stops": int(d["run_stop"].sum())})  # fmt: skip
        if name == "test" and online:
            _check_online(d, got, Path(online))
    levels = [(k, b, r) for k in ("step", "episode") for b in BEARING_DEG for r in RANGE_LOG]
    for kind, sb, sr in levels:
        if kind == "episode" and sb == 0 and sr == 0:
            continue  # no error: the same as per step
        level = (sb, sr, kind)
        val, test = (splits["val"], eps["val"]), (splits["test"], eps["test"])
        on_val = {radius: tracking_outcomes(*val, *level, radius) for radius in RADII}
        best = max(RADII, key=lambda rad: on_val[rad].mean())
        chosen = {"val": on_val[best], "test": tracking_outcomes(*test, *level, best)}  # val's R
        for name in splits:
            records.append({"split": name, "rule": "tracking", "errors": f"per {kind}",
                            "sigma_b_deg": sb, "sigma_r": sr, "radius": best,
                            "success": _rate(chosen[name]),
                            "run_stops": int(splits[name]["run_stop"].sum())})  # fmt: skip
        print(f"{kind}: sigma_b {sb}, sigma_r {sr}: R {best}, val "
              f"{100 * chosen['val'].mean():.1f}, test {100 * chosen['test'].mean():.1f}",
              flush=True)  # fmt: skip
    _write(records, out, {k: len(v) for k, v in eps.items()})


def _check_online(d: dict, got, online: Path) -> None:
    by_id = {r["episode_id"]: r for r in run_episodes(online)}
    same = 0
    for eid, (ok, step) in zip(d["episode_id"], got, strict=True):
        r = by_id[str(eid)]
        stop_step = len(r["actions"]) - 1 if r["called_stop"] else -1
        same += (int(r["success"]) == ok) and (stop_step == step)
    print(
        f"online check: {same} of {len(got)} episodes have the online run's outcome and STOP step"
    )
    if same != len(got):
        sys.exit("error: the replay does not match the online oracle_seen run")


def _write(records: list[dict], out: str, n: dict) -> None:
    head = ["rule", "errors drawn", "sigma_b (deg)", "mean abs. bearing error (deg)", "sigma_r (log)",
            "R (chosen on val)", f"val Success ({n['val']} episodes)",
            f"test Success [95% CI] ({n['test']} episodes)"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    flat = []
    for i in range(0, len(records), 2):
        v, t = records[i], records[i + 1]
        sb = v["sigma_b_deg"]
        mae = f"{0.798 * sb:.1f}" if sb != "" else ""
        lines.append(f"| {v['rule']} | {v['errors']} | {sb} | {mae} | {v['sigma_r']} | {v['radius']} | "
                     f"{100 * v['success'][0]:.1f} | {100 * t['success'][0]:.1f} "
                     f"[{100 * t['success'][1]:.1f}, {100 * t['success'][2]:.1f}] |")  # fmt: skip
        for r in (v, t):
            s = r.pop("success")
            flat.append({**r, "success": s[0], "ci_low": s[1], "ci_high": s[2]})
    with atomic_file(Path(out + ".md")) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_file(Path(out + ".csv")) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(flat[0]))
        w.writeheader()
        w.writerows(flat)
    print("\n".join(lines))


if __name__ == "__main__":
    counts = {"trace": (3,), "table": (3, 4)}  # the arguments each command takes
    if len(sys.argv) < 2 or len(sys.argv) - 2 not in counts.get(sys.argv[1], ()):
        sys.exit(__doc__)
    try:
        {"trace": trace, "table": table}[sys.argv[1]](*sys.argv[2:])
    except IgnavError as err:  # e.g. a missing episode file: one line, nothing written
        sys.exit(f"error: {err}")
