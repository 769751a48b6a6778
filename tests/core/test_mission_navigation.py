"""Navigation items in the mission executor, on a fake position (no plant): waypoints, loiters
that glide back, return to launch, and the refusals."""

from __future__ import annotations

import math

import pytest

from autopilot.core.mission import MissionExecutor
from autopilot.core.mission_items import LOCAL_SCALE, Frame, MissionCommand
from autopilot.core.mission_types import EndAction, Measured, MissionConfig
from autopilot.core.navigation import NavConfig
from autopilot.core.origin import GlobalOrigin
from autopilot.core.position import GlideModel, PositionEstimate
from autopilot.core.state import MissionItem
from autopilot.errors import MissionError

NAV = NavConfig(glide=GlideModel(2.2, 1.6, 0.5))
CONFIG = MissionConfig(nav=NAV, end_action=EndAction.HOLD_DEPTH)


def local(seq: int, command: MissionCommand, north: float, east: float, depth: float,
          p1: float = 0.0, p2: float = 0.0, p3: float = 0.0, p4: float = math.nan
          ) -> MissionItem:
    return MissionItem(seq, Frame.LOCAL_NED, command, int(seq == 0), 1, p1, p2, p3, p4,
                       round(north * LOCAL_SCALE), round(east * LOCAL_SCALE), depth)


def at(north: float, east: float, depth: float = 1.0, rate: float = 0.0) -> Measured:
    position = PositionEstimate(0.0, north, east, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01, True, 0.0)
    return Measured(depth, 0.0, 0.0, 0.0, rate, position)


def test_a_waypoint_is_a_yo_to_its_position_then_a_timed_hold() -> None:
    wp = local(0, MissionCommand.NAV_WAYPOINT, 3.0, 0.0, 2.0, p1=10.0, p2=0.2)
    ex = MissionExecutor([wp, local(1, MissionCommand.NAV_WAYPOINT, 0.0, 0.0, 2.0)], CONFIG,
                         start_seq=0, now=0.0, measured=at(0.0, 0.0, 0.5))
    targets = ex.step(1.0, at(0.0, 0.0, 0.6, rate=0.03))
    assert targets.depth_m == 2.0 and targets.pitch_rad < 0.0  # sinking, nose down: north
    assert targets.max_vertical_speed_m_s == NAV.rate_eco_m_s
    targets = ex.step(2.0, at(2.9, 0.0, 1.2, rate=0.03))  # within 0.2 m: hold here, level
    assert (targets.depth_m, targets.roll_rad, targets.pitch_rad) == (1.2, 0.0, 0.0)
    ex.step(11.0, at(2.9, 0.0, 1.2))
    assert ex.drain_reached() == []
    ex.step(12.1, at(2.9, 0.0, 1.2))
    assert ex.drain_reached() == [0] and ex.current_seq == 1


def test_a_loiter_glides_back_when_it_drifts_out_of_its_radius() -> None:
    loiter = local(0, MissionCommand.NAV_LOITER_UNLIM, 1.0, 1.0, 1.5, p3=0.3)
    ex = MissionExecutor([loiter], CONFIG, start_seq=0, now=0.0, measured=at(1.0, 1.0, 1.5))
    targets = ex.step(1.0, at(1.05, 1.0, 1.5))
    assert (targets.depth_m, targets.roll_rad, targets.pitch_rad) == (1.5, 0.0, 0.0)
    ex.step(2.0, at(1.0, 1.5, 1.5))  # 0.5 m east of it: a glide back west, rising first
    targets = ex.step(3.0, at(1.0, 1.5, 1.55, rate=-0.03))
    assert targets.depth_m == pytest.approx(1.5 - 0.5 * CONFIG.loiter_span_m)
    assert targets.roll_rad > 0.0  # rising, right side low: west
    targets = ex.step(4.0, at(1.0, 1.1, 1.3, rate=-0.03))  # within half the radius
    assert (targets.depth_m, targets.roll_rad, targets.pitch_rad) == (1.5, 0.0, 0.0)
    assert not ex.finished  # unlimited


def test_return_to_launch_ends_the_mission_and_surfaces() -> None:
    items = [local(0, MissionCommand.NAV_WAYPOINT, 2.0, 0.0, 2.0),
             MissionItem(1, Frame.MISSION, MissionCommand.NAV_RETURN_TO_LAUNCH, 0, 1, 0.0, 0.0,
                         0.0, 0.0, 0, 0, 0.0),
             local(2, MissionCommand.NAV_WAYPOINT, 5.0, 0.0, 2.0)]
    ex = MissionExecutor(items, CONFIG, start_seq=1, now=0.0, measured=at(2.0, 0.0, 1.0))
    targets = ex.step(1.0, at(2.0, 0.0, 0.95, rate=-0.03))
    assert targets.depth_m == NAV.top_depth_m
    assert targets.pitch_rad < 0.0  # rising nose down: south, home
    ex.step(2.0, at(0.1, 0.0, 1.5))
    assert ex.finished and ex.end_action is EndAction.SURFACE  # whatever MIS_END_ACTION says
    assert ex.drain_reached() == [1]


def test_navigation_needs_a_planner_and_global_frames_an_origin() -> None:
    wp = local(0, MissionCommand.NAV_WAYPOINT, 1.0, 0.0, 1.0)
    with pytest.raises(MissionError, match="navigation is not configured"):
        MissionExecutor([wp], MissionConfig(), start_seq=0, now=0.0, measured=at(0, 0))
    global_wp = MissionItem(0, Frame.GLOBAL_RELATIVE_ALT_INT, MissionCommand.NAV_WAYPOINT, 1, 1,
                            0.0, 0.0, 0.0, math.nan, -234_423_000, 1_519_148_000, -1.0)
    with pytest.raises(MissionError, match="global origin"):
        MissionExecutor([global_wp], CONFIG, start_seq=0, now=0.0, measured=at(0, 0))
    origin = GlobalOrigin(-234_423_000 - 90, 1_519_148_000)  # 1 m south of the waypoint
    ex = MissionExecutor([global_wp], CONFIG, start_seq=0, now=0.0, measured=at(0, 0),
                         origin=origin)
    targets = ex.step(1.0, at(0.0, 0.0, 0.6, rate=0.03))
    assert targets.pitch_rad < 0.0 and abs(targets.roll_rad) < 1e-6  # north


def test_without_a_position_estimate_a_leg_holds_level() -> None:
    wp = local(0, MissionCommand.NAV_WAYPOINT, 1.0, 0.0, 1.0)
    ex = MissionExecutor([wp], CONFIG, start_seq=0, now=0.0, measured=at(0, 0))
    targets = ex.step(1.0, Measured(0.8, 0.0, 0.0, 0.0))
    assert (targets.roll_rad, targets.pitch_rad) == (0.0, 0.0)
