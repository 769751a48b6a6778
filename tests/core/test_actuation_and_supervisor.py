"""The actuation path (where the pistons are, the minimum-move filter, open-loop strokes) and
the mission supervisor (stored mission, runs, outcomes and messages; no mode changes)."""

from __future__ import annotations

import math

import numpy as np

from autopilot.core.actuation import Actuation, pilot_from_sticks
from autopilot.core.mission_items import MissionCommand
from autopilot.core.mission_types import EndAction, MissionConfig
from autopilot.core.setpoints import Limits
from autopilot.core.state import MissionItem, Severity
from autopilot.core.supervisor import Completed, MissionSupervisor, Steer, now_of
from autopilot.link_contract import CommandFlags
from autopilot.model.hydrostatics import FRESH_WATER_KG_M3
from autopilot.model.vehicle import load_vehicle
from tests.core.pieces import estimate

RHO = FRESH_WATER_KG_M3
NAN4 = (math.nan, math.nan, math.nan, math.nan)
LIMITS = Limits(max_depth_m=10.0, angle_max_deg=30.0, angle_max_rad=math.radians(30.0),
                depth_speed_max_m_s=0.05, depth_accel_max_m_s2=0.01,
                angle_rate_max_rad_s=math.radians(2.0))


def test_known_positions_fall_back_to_the_last_command_then_the_trim() -> None:
    actuation = Actuation(load_vehicle())
    trim = actuation.allocation(RHO).trim_mm
    np.testing.assert_array_equal(actuation.known_mm(None, RHO), trim)
    partly = estimate(piston_mm=(10.0, math.nan, 30.0, math.nan))
    np.testing.assert_array_equal(actuation.known_mm(partly, RHO), [10.0, trim[1], 30.0, trim[3]])
    actuation.send(7, np.array([60.0, 61.0, 62.0, 63.0]), CommandFlags.ARMED, 0.0)
    np.testing.assert_array_equal(actuation.known_mm(partly, RHO), [10.0, 61.0, 30.0, 63.0])
    past_the_end = estimate(piston_mm=(101.5, -0.5, 50.0, 50.0))
    np.testing.assert_array_equal(actuation.hold_mm(past_the_end, RHO), [100.0, 0.0, 50.0, 50.0])


def test_the_minimum_move_filter_moves_all_four_together_and_never_holds_back_a_hold() -> None:
    actuation = Actuation(load_vehicle())
    first = actuation.send(1, np.array([50.0, 50.0, 50.0, 50.0]), CommandFlags.ARMED, 1.0)
    small = actuation.send(2, np.array([50.5, 49.6, 50.0, 50.9]), CommandFlags.ARMED, 1.0)
    assert small.target_mm == first.target_mm and small.tick == 2
    big = actuation.send(3, np.array([51.5, 49.6, 50.0, 50.9]), CommandFlags.ARMED, 1.0)
    assert big.target_mm == (51.5, 49.6, 50.0, 50.9)
    at_end = actuation.send(4, np.array([51.5, 49.6, 50.0, 100.0]), CommandFlags.ARMED, 1.0)
    assert at_end.target_mm[3] == 100.0, "a stroke end is always reached"
    hold = actuation.send(5, np.array([51.6, 49.6, 50.0, 100.0]), CommandFlags.HOLD, 1.0)
    assert hold.target_mm[0] == 51.6 and actuation.held


def test_open_loop_strokes() -> None:
    actuation = Actuation(load_vehicle())
    trim = actuation.allocation(RHO).trim_mm
    neutral = (0.0, 0.0, 0.5, 0.0)
    np.testing.assert_allclose(actuation.manual_mm(neutral, RHO), trim)
    up = actuation.manual_mm((0.0, 0.0, 1.0, 0.0), RHO)
    assert np.all(up >= trim) and actuation.pilot_buoyancy_mm((0.0, 0.0, 1.0, 0.0)) < 0.0
    np.testing.assert_array_equal(actuation.surface_mm(), actuation.upper_mm)
    assert pilot_from_sticks(2.0, -3.0, 1.5, 0.0) == (1.0, -1.0, 1.0, 0.0)
    assert pilot_from_sticks(math.nan, 0.0, 0.5, 0.0) is None


def _mission() -> tuple[MissionItem, ...]:
    change = MissionItem(0, 3, MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, 1, 1, 0.0, 0.0, 0.0,
                         0.0, 0, 0, -1.2)
    return (change, MissionItem(1, 2, MissionCommand.CONDITION_DELAY, 0, 1, 1.0, 0.0, 0.0, 0.0,
                                0, 0, 0.0))


def test_the_supervisor_stores_starts_steers_and_completes() -> None:
    supervisor = MissionSupervisor()
    now = now_of(estimate(t_s=0.0, depth_m=1.0))
    assert now is not None
    config = MissionConfig(end_action=EndAction.HOLD_DEPTH, max_vertical_speed_m_s=0.05)
    assert supervisor.start(0, config, now)[0].reason == "AUTO: no mission stored"
    assert supervisor.replace(_mission()).accepted and supervisor.version == 1
    decision, messages = supervisor.start(0, config, now)
    assert decision.accepted and [m.text for m in messages] == ["Mission started at item 0"]
    assert not supervisor.replace(_mission()).accepted, "not while it runs"
    outcome = supervisor.step(now, 0.02, LIMITS)
    assert isinstance(outcome, Steer) and outcome.targets.depth_m == 1.0 + 0.05 * 0.02
    t_s, outcome = 0.0, supervisor.step(now, 0.02, LIMITS)
    while not isinstance(outcome, Completed):
        t_s += 0.5
        arrived = now_of(estimate(t_s=t_s, depth_m=1.2))
        assert arrived is not None and t_s < 60.0
        outcome = supervisor.step(arrived, 0.5, LIMITS)
    assert outcome.end_action is EndAction.HOLD_DEPTH and outcome.hold_depth_m == 1.2
    assert outcome.message.text == "Mission complete"
    assert supervisor.drain_reached() == [0, 1] and supervisor.current == 2
    assert not supervisor.active and supervisor.first_to_run() == 0


def test_the_supervisor_pauses_resumes_and_drops_with_messages() -> None:
    supervisor = MissionSupervisor()
    supervisor.replace(_mission())
    now = now_of(estimate(t_s=0.0, depth_m=1.0))
    assert now is not None
    assert supervisor.drop("stopped") is None, "nothing to drop"
    supervisor.start(1, MissionConfig(), now)
    assert supervisor.pause(now).text == "Mission paused at item 1" and supervisor.paused
    assert supervisor.resume(now).text == "Mission resumed at item 1" and not supervisor.paused
    assert not supervisor.set_current(5, now, False).accepted
    assert supervisor.set_current(0, now, False).accepted and supervisor.current == 0
    dropped = supervisor.drop("interrupted")
    assert dropped is not None and dropped.severity is Severity.WARNING
    assert dropped.text == "Mission interrupted at item 0" and not supervisor.active
