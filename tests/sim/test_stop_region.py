"""The expert's stop region: the pure state test, its settings, and the region expert in a room."""

from __future__ import annotations

import math

import pytest

from ignav.errors import IgnavError
from ignav.sim.agent import AgentState, heading_rad
from ignav.sim.experts import (
    OracleExpert,
    RegionStop,
    StopRegion,
    expert_spec,
    heading_difference_deg,
    in_stop_region,
    stop_region_of,
)
from ignav.sim.nav import NavGrid
from ignav.sim.scenes import custom_scene
from ignav.task import STOP

REGION = StopRegion(radius=0.75, angle_deg=30.0)


def test_in_stop_region_hand_cases():
    goal = heading_rad(0)
    assert in_stop_region(0.5, heading_rad(0), goal, REGION)
    assert in_stop_region(0.5, heading_rad(1), goal, REGION)  # one 30-degree turn off
    assert in_stop_region(0.5, heading_rad(11), goal, REGION)  # ... either side (wraps at 0)
    assert not in_stop_region(0.5, heading_rad(2), goal, REGION)  # 60 degrees off
    assert not in_stop_region(0.75, heading_rad(0), goal, REGION)  # radius is exclusive
    assert not in_stop_region(math.inf, heading_rad(0), goal, REGION)
    assert in_stop_region(0.0, heading_rad(6), heading_rad(6), StopRegion(0.1, 0.0))
    assert heading_difference_deg(math.radians(350), math.radians(10)) == pytest.approx(20)


def test_stop_region_settings():
    assert stop_region_of(None) is None and stop_region_of({"kind": "pose"}) is None
    assert stop_region_of({"kind": "region", "radius": 0.5}) == StopRegion(0.5, 30.0)
    for bad, match in (
        ({"kind": "near"}, r"stop_region\.kind='near': choose one of \['pose', 'region'\]"),
        (
            {"kind": "region", "radius": 0},
            r"stop_region\.radius=0 must be a distance in metres > 0",
        ),
        ({"kind": "region", "angle_deg": 200}, r"stop_region\.angle_deg=200 must be in \[0, 180\]"),
        (
            {"kind": "region", "size": 1},
            r"unknown data\.expert\.stop_region setting\(s\) \['size'\]",
        ),
    ):
        with pytest.raises(IgnavError, match=match):
            stop_region_of(bad)
    # `pose` (today's behaviour) leaves the spec, and so old fingerprints, as they were.
    base = {"kind": "oracle", "noise": 0.0, "stop_radius": 0.25, "keep_failed": False}
    assert expert_spec({**base, "stop_region": {"kind": "pose", "radius": 0.5}}) == base
    region = expert_spec({**base, "stop_region": {"kind": "region"}})["stop_region"]
    assert region == {"kind": "region", "radius": 0.75, "angle_deg": 30.0}


def test_region_expert_stops_on_entering_the_region_the_pose_expert_walks_on():
    nav = NavGrid(custom_scene(4.0, 3.0))
    goal, goal_heading = (3.0, 1.5), heading_rad(0)  # the goal view looks along +x
    field = nav.distance_field(goal)
    region = RegionStop(
        OracleExpert(nav, goal, goal_heading, field=field), field, goal_heading, REGION
    )
    pose = OracleExpert(nav, goal, goal_heading, field=field)
    # Walking along +x towards the goal, facing the goal heading: 1.0 m away is outside, 0.5 m inside.
    far, near = AgentState(2.0, 1.5, 0), AgentState(2.5, 1.5, 0)
    assert region.next_action(far) == pose.next_action(far) != STOP
    assert region.next_action(near) == STOP and pose.next_action(near) != STOP
    # Inside the radius but facing away (180 degrees): not a STOP state; it acts as the pose expert.
    away = AgentState(2.5, 1.5, 6)
    assert region.next_action(away) == pose.next_action(away) != STOP
