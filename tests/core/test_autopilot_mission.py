"""AUTO in the Autopilot, on simulated time with the level fake vehicle of tests.core.fakes (its
depth is whatever the test sets): starting by MISSION_START and by mode AUTO, refusals,
MISSION_CURRENT and items reached in order, pause and resume, jumps, the end action both ways,
and failsafes that interrupt a mission for good."""

from __future__ import annotations

import math

import pytest

from autopilot.core.mission_items import Frame, MissionCommand
from autopilot.core.state import MissionItem, Mode
from autopilot.link_contract import McuStatus
from tests.core.fakes import Rig

DEG = math.pi / 180.0


def item(seq: int, command: MissionCommand, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0,
         depth_m: float = 0.0) -> MissionItem:
    depth_item = command in (MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT,
                             MissionCommand.NAV_LOITER_TIME)
    frame = Frame.GLOBAL_RELATIVE_ALT_INT if depth_item else Frame.MISSION
    return MissionItem(seq, int(frame), int(command), int(seq == 0), 1, p1, p2, p3, 0.0, 0, 0,
                       -depth_m)


MISSION = (
    item(0, MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, depth_m=1.2),
    item(1, MissionCommand.CONDITION_DELAY, p1=10.0),
    item(2, MissionCommand.NAV_ATTITUDE_TIME, p1=4.0, p2=10.0, p3=-5.0),
)


def armed_with(mission: tuple[MissionItem, ...] = MISSION, depth_m: float = 1.0,
               **params: float) -> Rig:
    rig = Rig()
    for name, value in params.items():
        rig.params.set(name, value)
    rig.armed_in(Mode.ALT_HOLD, depth_m)
    assert rig.autopilot.replace_mission(mission).accepted
    return rig


def reached_times(rig: Rig, seconds: float) -> list[tuple[int, float]]:
    """Run `seconds` tick by tick; (seq, vehicle time s) of every item reached."""
    out = []
    for _ in range(round(seconds / 0.02)):
        rig.run(0.02)
        out += [(seq, rig.t_s) for seq in rig.autopilot.drain_items_reached()]
    return out


def test_mission_start_runs_the_items_in_order_then_surfaces() -> None:
    rig = armed_with()
    assert rig.autopilot.start_mission(0).accepted
    assert rig.texts() == ["Mission started at item 0"]
    rig.run(1.0)
    status = rig.autopilot.status()
    assert (status.mode, status.mission_current) == (Mode.AUTO, 0)
    # the depth reference moves towards 1.2 m at MIS_VSPD_MAX (5 cm/s) from the measured 1.0 m
    assert status.target_depth_m == pytest.approx(1.0 + 0.05 * 1.0, abs=0.002)
    assert (status.target_roll_rad, status.target_pitch_rad) == (0.0, 0.0)
    rig.depth_m = 1.2
    t_start = rig.t_s
    events = reached_times(rig, 20.0)
    assert [seq for seq, _ in events] == [0, 1, 2]
    t0, t1, t2 = (t for _, t in events)
    assert t0 - t_start < 2.0  # the depth filter takes the new reading within a second or two
    assert t1 - t0 == pytest.approx(10.0, abs=0.05)
    assert t2 - t1 == pytest.approx(4.0, abs=0.05)
    status = rig.autopilot.status()
    assert (status.mode, status.mission_current) == (Mode.SURFACE, 3)
    assert "Mission complete" in rig.texts()
    assert rig.autopilot.drain_items_reached() == []


def test_attitude_leg_targets_are_clipped_to_angle_max_and_logged() -> None:
    mission = (item(0, MissionCommand.NAV_ATTITUDE_TIME, p1=5.0, p2=25.0, p3=-5.0),)
    rig = armed_with(mission, ANGLE_MAX=20.0)
    assert rig.autopilot.start_mission(0).accepted
    record = rig.run(1.0).record
    status = rig.autopilot.status()
    assert status.target_roll_rad == pytest.approx(20.0 * DEG)
    assert status.target_pitch_rad == pytest.approx(-5.0 * DEG)
    assert status.target_depth_m == pytest.approx(1.0, abs=0.01)  # the depth is kept
    assert record.target_roll_rad == pytest.approx(20.0 * DEG) and record.mission_seq == 0
    assert record.mode == Mode.AUTO


def test_mode_auto_starts_at_the_current_item_and_after_the_end_from_the_start() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.set_mission_current(2).accepted
    assert rig.autopilot.request_mode(Mode.AUTO).accepted  # how MAVSDK starts a mission
    assert rig.autopilot.status().mission_current == 2
    assert [seq for seq, _ in reached_times(rig, 5.0)] == [2]
    assert rig.autopilot.status().mission_current == 3
    assert rig.autopilot.request_mode(Mode.AUTO).accepted
    assert rig.autopilot.status().mission_current == 0


def test_refusals_name_the_reason() -> None:
    rig = Rig()
    rig.run(0.5)
    assert rig.autopilot.start_mission(0).reason == "AUTO: arm first"
    assert rig.autopilot.request_arm(True, False).accepted
    assert rig.autopilot.start_mission(0).reason == "AUTO: no mission stored"
    assert rig.autopilot.replace_mission(MISSION).accepted
    assert rig.autopilot.start_mission(5).reason == "AUTO: no mission item 5 (mission has 3)"
    rig.texts()
    assert rig.autopilot.request_mode(Mode.AUTO).accepted
    assert rig.autopilot.request_mode(Mode.MANUAL).accepted
    assert rig.autopilot.pause_mission().reason == "no mission running to pause"
    assert rig.autopilot.resume_mission().reason == "no paused mission to resume"
    rig.run(2.0, status=McuStatus.IMU_FAULT)
    rig.texts()
    assert rig.autopilot.request_mode(Mode.AUTO).reason == "AUTO: IMU not healthy"
    assert rig.texts()[-1] == "Mode change refused: AUTO: IMU not healthy"


def test_a_running_mission_cannot_be_replaced() -> None:
    rig = armed_with()
    assert rig.autopilot.start_mission(0).accepted
    assert rig.autopilot.replace_mission(()).reason == (
        "mission running: leave AUTO before replacing it")
    assert rig.autopilot.mission_items() == MISSION


def test_pause_holds_the_measured_depth_level_and_resume_finishes_the_item() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.start_mission(1).accepted
    rig.run(3.0)
    rig.depth_m = 1.3
    rig.run(3.0)  # the estimate follows the reading
    assert rig.autopilot.pause_mission().accepted
    status = rig.autopilot.status()
    assert status.mode is Mode.ALT_HOLD and status.mission_current == 1
    assert status.target_depth_m == pytest.approx(1.3, abs=0.01)
    assert (status.target_roll_rad, status.target_pitch_rad) == (0.0, 0.0)
    assert rig.autopilot.pause_mission().accepted  # already paused: nothing changes
    assert reached_times(rig, 30.0) == []  # the item's clock stands still
    assert rig.autopilot.resume_mission().accepted
    assert rig.autopilot.status().mode is Mode.AUTO
    assert rig.texts()[-2:] == ["Mission paused at item 1", "Mission resumed at item 1"]
    t_resumed = rig.t_s
    events = reached_times(rig, 10.0)
    assert events[0][0] == 1
    assert events[0][1] - t_resumed == pytest.approx(10.0 - 6.0, abs=0.05)


def test_alt_hold_and_auto_requests_pause_and_resume_as_mavsdk_does() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.start_mission(1).accepted
    rig.run(2.0)
    assert rig.autopilot.request_mode(Mode.ALT_HOLD).accepted
    rig.run(5.0)
    assert rig.autopilot.request_mode(Mode.AUTO).accepted
    t_resumed = rig.t_s
    events = reached_times(rig, 10.0)
    assert events[0][0] == 1 and events[0][1] - t_resumed == pytest.approx(8.0, abs=0.05)


def test_another_mode_ends_a_paused_mission() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.start_mission(1).accepted
    assert rig.autopilot.pause_mission().accepted
    assert rig.autopilot.request_mode(Mode.GUIDED).accepted
    assert "Mission stopped at item 1" in rig.texts()
    assert rig.autopilot.resume_mission().reason == "no paused mission to resume"
    assert rig.autopilot.replace_mission(MISSION).accepted  # nothing runs any more


def test_set_current_jumps_and_can_refill_the_jump_counters() -> None:
    mission = (
        item(0, MissionCommand.CONDITION_DELAY, p1=1.0),
        item(1, MissionCommand.DO_JUMP, p1=0.0, p2=1.0),
        item(2, MissionCommand.CONDITION_DELAY, p1=5.0),
        item(3, MissionCommand.CONDITION_DELAY, p1=5.0),
    )
    rig = armed_with(mission)
    assert rig.autopilot.start_mission(0).accepted
    assert [seq for seq, _ in reached_times(rig, 3.0)] == [0, 0]
    assert rig.autopilot.status().mission_current == 2
    assert rig.autopilot.set_mission_current(0, reset_jumps=True).accepted
    assert [seq for seq, _ in reached_times(rig, 3.0)] == [0, 0]  # 2 abandoned, not reached
    assert rig.autopilot.set_mission_current(3).accepted
    t_jump = rig.t_s
    events = reached_times(rig, 6.0)
    assert [seq for seq, _ in events] == [3]
    assert events[0][1] - t_jump == pytest.approx(5.0, abs=0.05)
    assert rig.autopilot.status().mode is Mode.SURFACE


def test_set_current_outside_auto_is_where_the_next_start_begins() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.set_mission_current(2).accepted
    assert rig.autopilot.status().mode is Mode.ALT_HOLD
    assert rig.autopilot.request_mode(Mode.AUTO).accepted
    assert rig.autopilot.status().mission_current == 2


@pytest.mark.parametrize(("action", "mode"), [(0.0, Mode.ALT_HOLD), (1.0, Mode.SURFACE)])
def test_end_action(action: float, mode: Mode) -> None:
    rig = armed_with(depth_m=1.2, MIS_END_ACTION=action)
    assert rig.autopilot.start_mission(0).accepted
    rig.run(16.0)
    status = rig.autopilot.status()
    assert (status.mode, status.mission_current) == (mode, 3)
    if mode is Mode.ALT_HOLD:  # the last depth target, level
        assert status.target_depth_m == pytest.approx(1.2)
        assert (status.target_roll_rad, status.target_pitch_rad) == (0.0, 0.0)
    else:
        assert status.target_depth_m is None
    assert "Mission complete" in rig.texts()


def test_leak_interrupts_the_mission_which_never_resumes_by_itself() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.start_mission(1).accepted
    rig.run(4.0)
    rig.run(1.0, leak=True)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert "Mission interrupted at item 1" in rig.texts()
    assert reached_times(rig, 30.0) == []  # the leak cleared, still no mission
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.autopilot.status().mission_current == 1
    assert rig.autopilot.request_mode(Mode.AUTO).accepted  # afresh, at the interrupted item
    t_start = rig.t_s
    events = reached_times(rig, 12.0)
    assert events[0][0] == 1 and events[0][1] - t_start == pytest.approx(10.0, abs=0.05)


def test_max_depth_failsafe_holding_depth_ends_the_mission() -> None:
    rig = armed_with(depth_m=1.2, MAX_DEPTH=1.5, FS_MAXD_ENABLE=2.0)
    assert rig.autopilot.start_mission(1).accepted
    rig.depth_m = 1.6
    rig.run(5.0)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD
    assert "Mission interrupted at item 1" in rig.texts()
    assert rig.autopilot.resume_mission().reason == "no paused mission to resume"
    assert reached_times(rig, 15.0) == []


def test_a_failsafe_during_a_pause_ends_the_mission() -> None:
    rig = armed_with(depth_m=1.2, FS_LEAK_ENABLE=2.0)
    assert rig.autopilot.start_mission(1).accepted
    assert rig.autopilot.pause_mission().accepted
    rig.run(1.0, leak=True)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD
    assert "Mission interrupted at item 1" in rig.texts()
    assert rig.autopilot.resume_mission().reason == "no paused mission to resume"


def test_disarming_ends_the_mission() -> None:
    rig = armed_with(depth_m=1.2)
    assert rig.autopilot.start_mission(1).accepted
    assert rig.autopilot.request_arm(False, True).accepted  # forced: it is under water
    status = rig.autopilot.status()
    assert status.mode is Mode.ALT_HOLD and not status.armed
    assert "Mission stopped at item 1" in rig.texts()
    assert reached_times(rig, 12.0) == []
