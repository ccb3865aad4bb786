"""The goal-in-view turn split: where the expert turns and the goal is in view, does the policy turn
the way the expert does, and how does the rule "turn towards the goal" fare, by the goal's bearing.

On frames whose label is a turn (TURN_LEFT / TURN_RIGHT) and whose episode's goal position is in
view (`ignav.sim.visibility.in_view`), binned by |bearing| of the goal in the agent's frame
(`ignav.sim.visibility.bearing`: positive to the left), each row holds:

- `frames`: how many such frames;
- `rule`: the share where "turn towards the goal" (TURN_LEFT for bearing > 0, else TURN_RIGHT)
  equals the expert's turn (the rule's accuracy, equivalently how often the expert turns towards
  the goal);
- `policy`: the share where the policy's arg-max action equals the expert's turn;
- `policy_towards`: the share where the policy's arg-max is the turn towards the goal;
- `policy_turns`: the share where the policy turns at all (either way);
- `policy_direction`: among the frames where the policy turns, the share in the expert's direction.

    rows = policy_turn_split(module, datamodule, split="test")
    print(turn_split_markdown(rows, "tiny random"))

Pieces: `goal_bearing_frames` (per stored frame, degrees), `turn_onsets` (frames whose previous
action was not a turn: where a turn starts, so the previous-action prior cannot carry it),
`turn_split` (the table from plain arrays, tested on a hand-made case).
"""

from __future__ import annotations

import math

import numpy as np

from ignav.task import TURN_LEFT, TURN_RIGHT

BINS_DEG = (0.0, 10.0, 20.0, 30.0, 45.0)  # |bearing| bins; in view means |bearing| <= hfov/2


def goal_bearing_frames(store) -> np.ndarray:
    """float64 [num_frames]: bearing (degrees, positive left) of the episode's goal position."""
    from ignav.sim.visibility import bearing

    ep = store.episodes
    goals = store.read_goals("position", slice(None))
    pos = store.read_frames("position", 0, store.num_frames)
    heading = store.read_frames("heading", 0, store.num_frames)
    out = np.zeros(store.num_frames, np.float64)
    for e in range(store.num_episodes):
        gx, gy = float(goals[e][0]), float(goals[e][1])
        s = int(ep["frame_start"][e])
        for f in range(s, s + int(ep["num_steps"][e])):
            out[f] = bearing(float(pos[f, 0]), float(pos[f, 1]), float(heading[f]), gx, gy)
    return np.degrees(out)


def towards(bearing_deg: np.ndarray) -> np.ndarray:
    """The turn towards the goal: TURN_LEFT where the bearing is positive (left), else TURN_RIGHT."""
    return np.where(np.asarray(bearing_deg) > 0, TURN_LEFT, TURN_RIGHT)


def _share(hit: np.ndarray) -> float:
    return float(hit.mean()) if len(hit) else math.nan


def turn_onsets(actions: np.ndarray, frame_start: np.ndarray, num_steps: np.ndarray) -> np.ndarray:
    """bool [frames]: the previous executed action of the episode was not a turn (or there was
    none): the frames where a turn would start rather than continue."""
    actions = np.asarray(actions)
    prev = np.concatenate([[-1], actions[:-1]])
    prev[np.asarray(frame_start, np.int64)[np.asarray(num_steps) > 0]] = -1  # episode starts
    return (prev != TURN_LEFT) & (prev != TURN_RIGHT)


def turn_split(
    preds: np.ndarray,
    labels: np.ndarray,
    in_view: np.ndarray,
    bearing_deg: np.ndarray,
    bins: tuple[float, ...] = BINS_DEG,
    select: np.ndarray | None = None,
) -> list[dict]:
    """Rows per |bearing| bin [lo, hi) (the last bin includes hi) and "all" over frames where the
    policy's prediction is known (preds >= 0), the goal is in view and the label is a turn (and,
    if given, `select` holds: e.g. `turn_onsets`)."""
    preds, labels = np.asarray(preds), np.asarray(labels)
    in_view, bearing_deg = np.asarray(in_view, bool), np.asarray(bearing_deg, float)
    turn = (labels == TURN_LEFT) | (labels == TURN_RIGHT)
    base = (preds >= 0) & in_view & turn
    if select is not None:
        base &= np.asarray(select, bool)
    absb = np.abs(bearing_deg)
    edges = [(bins[i], bins[i + 1]) for i in range(len(bins) - 1)]
    rows = []
    for name, lo, hi in [(f"{lo:g}-{hi:g}", lo, hi) for lo, hi in edges] + [("all", None, None)]:
        sel = base.copy()
        if lo is not None:
            last = hi == bins[-1]
            sel &= (absb >= lo) & ((absb <= hi) if last else (absb < hi))
        p, y, rule = preds[sel], labels[sel], towards(bearing_deg[sel])
        turns = (p == TURN_LEFT) | (p == TURN_RIGHT)
        rows.append(
            {
                "bearing_deg": name,
                "frames": int(sel.sum()),
                "rule": _share(rule == y),
                "policy": _share(p == y),
                "policy_towards": _share(p == rule),
                "policy_turns": _share(turns),
                "policy_direction": _share(p[turns] == y[turns]),
            }
        )
    return rows


def turn_split_markdown(rows: list[dict], title: str = "Goal-in-view turn split") -> str:
    """The rows of `turn_split` as a markdown table."""
    pct = lambda v: "-" if math.isnan(v) else f"{100 * v:.1f}%"  # noqa: E731
    lines = [
        f"### {title}",
        "",
        "| goal bearing (deg) | expert-turn frames | rule 'turn towards goal' = expert | "
        "policy = expert | policy turns towards goal | policy turns | its direction = expert |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['bearing_deg']} | {r['frames']} | {pct(r['rule'])} | {pct(r['policy'])} | "
            f"{pct(r['policy_towards'])} | {pct(r['policy_turns'])} | "
            f"{pct(r['policy_direction'])} |"
        )
    return "\n".join(lines) + "\n"


def policy_turn_split(
    module, datamodule, split: str = "test", batch_size: int = 64, onsets: bool = False
) -> list[dict]:
    """`turn_split` of a fitted GCBC module on a TrajectoryDataModule split's labels (`onsets`:
    only the frames where the previous executed action was not a turn, `turn_onsets`)."""
    from ignav.data.goal_view import goal_in_view_frames
    from ignav.eval.predictions import split_predictions

    ds, store, preds = split_predictions(module, datamodule, split, batch_size)
    view = goal_in_view_frames(store)
    bear = goal_bearing_frames(store)
    select = None
    if onsets:
        ep = store.episodes
        actions = store.read_frames("action", 0, store.num_frames)
        select = turn_onsets(actions, ep["frame_start"], ep["num_steps"])
    return turn_split(preds, ds.labels.numpy(), view, bear, select=select)
