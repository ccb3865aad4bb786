"""The goal-in-view turn split on a hand-made case, and the goal bearings of a store's frames."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ignav.analysis.turn_split import goal_bearing_frames, towards, turn_split, turn_split_markdown
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT

L, R, F = TURN_LEFT, TURN_RIGHT, MOVE_FORWARD


def _row(rows, name):
    return next(r for r in rows if r["bearing_deg"] == name)


def test_towards_turns_left_for_a_goal_on_the_left():
    assert towards(np.array([25.0, -25.0, 0.0])).tolist() == [L, R, R]


def test_turn_split_counts_by_bearing_bin():
    # bearing, in view, expert label, policy prediction
    frames = [
        (25.0, True, L, L),  # 20-30: rule right, policy right
        (-22.0, True, R, L),  # 20-30: rule right, policy turns the wrong way
        (28.0, True, R, F),  # 20-30: expert turns away (rule wrong), policy goes forward
        (-24.0, True, R, R),  # 20-30: both right
        (5.0, True, L, R),  # 0-10: rule right, policy wrong way
        (45.0, True, L, L),  # 30-45 (the last bin includes 45)
        (25.0, False, L, R),  # not in view: left out
        (25.0, True, F, F),  # the expert does not turn: left out
        (-25.0, True, R, -1),  # not covered by the policy's windows: left out
        (12.0, True, STOP, L),  # the expert does not turn: left out
    ]
    b, v, y, p = (np.array(c) for c in zip(*frames, strict=True))
    rows = turn_split(p, y, v, b)
    assert [r["bearing_deg"] for r in rows] == ["0-10", "10-20", "20-30", "30-45", "all"]
    r = _row(rows, "20-30")
    assert r["frames"] == 4
    assert r["rule"] == 3 / 4  # the expert turned away from the goal once
    assert r["policy"] == 2 / 4
    assert r["policy_towards"] == 2 / 4  # L at +25, R at -24
    assert r["policy_turns"] == 3 / 4
    assert r["policy_direction"] == 2 / 3
    assert _row(rows, "10-20")["frames"] == 0 and math.isnan(_row(rows, "10-20")["policy"])
    assert _row(rows, "0-10") == {
        "bearing_deg": "0-10", "frames": 1, "rule": 1.0, "policy": 0.0, "policy_towards": 0.0,
        "policy_turns": 1.0, "policy_direction": 0.0,
    }  # fmt: skip
    assert _row(rows, "30-45")["frames"] == 1 and _row(rows, "all")["frames"] == 6
    assert _row(rows, "all")["rule"] == 5 / 6 and _row(rows, "all")["policy"] == 3 / 6
    md = turn_split_markdown(rows, "t")
    assert "| 20-30 | 4 | 75.0% | 50.0% | 50.0% | 75.0% | 66.7% |" in md
    assert "| 10-20 | 0 | - |" in md


def test_goal_bearing_frames_is_the_goal_angle_in_the_agent_frame():
    # Two episodes of two frames; goal 0 at (2, 0), goal 1 at (0, 0).
    store = SimpleNamespace(
        num_frames=4,
        num_episodes=2,
        episodes={"frame_start": np.array([0, 2]), "num_steps": np.array([2, 2])},
        read_goals=lambda name, sel: np.array([[2.0, 0.0], [0.0, 0.0]])[sel],
        read_frames=lambda name, lo, hi: {
            "position": np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]),
            "heading": np.array([0.0, math.pi / 2, 0.0, 0.0]),
        }[name][lo:hi],
    )
    got = goal_bearing_frames(store)
    # Ahead; on the right of an agent facing +y; on the right (-y) of one facing +x; behind.
    np.testing.assert_allclose(got, [0.0, -90.0, -90.0, 180.0], atol=1e-9)


def test_turn_onsets_are_frames_whose_previous_action_was_not_a_turn():
    from ignav.analysis.turn_split import turn_onsets

    # Two episodes: [L, L, F, R] and [R, R]; the second's first frame follows no action of its own.
    actions = np.array([L, L, F, R, R, R])
    got = turn_onsets(actions, np.array([0, 4]), np.array([4, 2]))
    assert got.tolist() == [True, False, False, True, True, False]
    frames = np.ones(6, bool)
    rows = turn_split(actions, actions, frames, np.full(6, 20.0), select=got)
    assert _row(rows, "all")["frames"] == 3  # frames 0, 3, 4 (the forward frame is no turn)
