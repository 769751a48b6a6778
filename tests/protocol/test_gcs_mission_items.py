"""Mission item validation at upload (autopilot.core.mission_items), command by command."""

from __future__ import annotations

from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.mission_items import (
    Frame,
    MissionCommand,
    MissionLimits,
    MissionResult,
    check_item,
)
from autopilot.core.state import MissionItem

LIMITS = MissionLimits(max_depth_m=10.0, max_angle_deg=30.0)
NAN = float("nan")


def item(command: int, frame: int = Frame.MISSION, p1: float = 0.0, p2: float = 0.0,
         p3: float = 0.0, p4: float = 0.0, x: int = 0, y: int = 0, z: float = 0.0,
         seq: int = 1, current: int = 0, autocontinue: int = 1) -> MissionItem:
    return MissionItem(seq, frame, command, current, autocontinue, p1, p2, p3, p4, x, y, z)


def test_numbers_match_the_dialect() -> None:
    for member in MissionResult:
        assert getattr(apm, f"MAV_MISSION_{member.name}") == member.value
    for command in MissionCommand:
        assert getattr(apm, f"MAV_CMD_{command.name}") == command.value
    for frame in Frame:
        assert getattr(apm, f"MAV_FRAME_{frame.name}") == frame.value


ACCEPTED_ITEMS: list[MissionItem] = [
    item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT, z=-0.17),
    item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT, p1=2, z=-10.0),
    item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT, z=0.0),
    item(MissionCommand.NAV_LOITER_TIME, Frame.GLOBAL_RELATIVE_ALT_INT, p1=60.0, z=-0.58,
         x=-175_000_000, y=1_462_500_000),
    item(MissionCommand.CONDITION_DELAY, p1=30.0),
    item(MissionCommand.CONDITION_DELAY, Frame.GLOBAL_RELATIVE_ALT, p1=0.0),
    item(MissionCommand.NAV_ATTITUDE_TIME, p1=10.0, p2=-30.0, p3=15.0, x=-50),  # mm/s
    item(MissionCommand.NAV_ATTITUDE_TIME, p1=10.0, x=1000),
    item(MissionCommand.CONDITION_YAW, p1=359.0, p2=5.0, p3=-1.0, p4=1.0),
    item(MissionCommand.DO_CHANGE_SPEED, p1=1.0, p2=0.3, p3=-1.0),
    item(MissionCommand.DO_CHANGE_SPEED, p1=0.0, p2=-1.0, p3=50.0),
    item(MissionCommand.DO_JUMP, p1=0.0, p2=3.0),
    item(MissionCommand.DO_JUMP, p1=4.0, p2=-1.0),
]


@pytest.mark.parametrize("candidate", ACCEPTED_ITEMS)
def test_accepted_items(candidate: MissionItem) -> None:
    check = check_item(candidate, count=5, limits=LIMITS)
    assert check.accepted, check.reason


REFUSED: list[tuple[MissionItem, MissionResult]] = [
    (item(22, Frame.GLOBAL_RELATIVE_ALT_INT), MissionResult.UNSUPPORTED),  # NAV_TAKEOFF
    (item(183), MissionResult.UNSUPPORTED),  # DO_SET_SERVO
    (item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.MISSION, z=-1.0),
     MissionResult.UNSUPPORTED_FRAME),
    (item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_INT, z=-1.0),
     MissionResult.UNSUPPORTED_FRAME),  # AMSL
    (item(MissionCommand.CONDITION_DELAY, 1, p1=1.0), MissionResult.UNSUPPORTED_FRAME),
    (item(MissionCommand.CONDITION_DELAY, 8, p1=1.0), MissionResult.UNSUPPORTED_FRAME),
    (item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT, z=-10.5),
     MissionResult.INVALID_PARAM7),
    (item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT, z=NAN),
     MissionResult.INVALID_PARAM7),
    (item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT, p1=1.5),
     MissionResult.INVALID_PARAM1),
    (item(MissionCommand.NAV_LOITER_TIME, Frame.GLOBAL_RELATIVE_ALT_INT, p1=-1.0, z=-1.0),
     MissionResult.INVALID_PARAM1),
    (item(MissionCommand.NAV_LOITER_TIME, Frame.GLOBAL_RELATIVE_ALT_INT, p1=5.0, z=1.0),
     MissionResult.INVALID_PARAM7),
    (item(MissionCommand.CONDITION_DELAY, p1=NAN), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.CONDITION_DELAY, p1=1e9), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.NAV_ATTITUDE_TIME, p1=0.0), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.NAV_ATTITUDE_TIME, p1=5.0, p2=31.0), MissionResult.INVALID_PARAM2),
    (item(MissionCommand.NAV_ATTITUDE_TIME, p1=5.0, p3=NAN), MissionResult.INVALID_PARAM3),
    (item(MissionCommand.NAV_ATTITUDE_TIME, p1=5.0, x=1001), MissionResult.INVALID_PARAM5_X),
    (item(MissionCommand.CONDITION_YAW, p1=360.0), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.CONDITION_YAW, p1=90.0, p2=-1.0), MissionResult.INVALID_PARAM2),
    (item(MissionCommand.CONDITION_YAW, p1=90.0, p3=2.0), MissionResult.INVALID_PARAM3),
    (item(MissionCommand.CONDITION_YAW, p1=90.0, p4=0.5), MissionResult.INVALID_PARAM4),
    (item(MissionCommand.DO_CHANGE_SPEED, p1=4.0), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.DO_CHANGE_SPEED, p2=2.5), MissionResult.INVALID_PARAM2),
    (item(MissionCommand.DO_CHANGE_SPEED, p2=0.1, p3=101.0), MissionResult.INVALID_PARAM3),
    (item(MissionCommand.DO_JUMP, p1=1.0, p2=1.0), MissionResult.INVALID_PARAM1),  # itself
    (item(MissionCommand.DO_JUMP, p1=5.0, p2=1.0), MissionResult.INVALID_PARAM1),  # outside
    (item(MissionCommand.DO_JUMP, p1=2.5, p2=1.0), MissionResult.INVALID_PARAM1),
    (item(MissionCommand.DO_JUMP, p1=2.0, p2=-2.0), MissionResult.INVALID_PARAM2),
    (item(MissionCommand.DO_JUMP, p1=2.0, p2=1.5), MissionResult.INVALID_PARAM2),
    (item(MissionCommand.CONDITION_DELAY, p1=1.0, current=2), MissionResult.INVALID),
    (item(MissionCommand.CONDITION_DELAY, p1=1.0, autocontinue=-1), MissionResult.INVALID),
]


@pytest.mark.parametrize(("candidate", "result"), REFUSED)
def test_refused_items_name_the_precise_result(candidate: MissionItem,
                                               result: MissionResult) -> None:
    check = check_item(candidate, count=5, limits=LIMITS)
    assert check.result is result
    assert check.reason.startswith(f"item {candidate.seq}:")


def test_limits_come_from_the_arguments() -> None:
    deep: Any = item(MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT,
                     Frame.GLOBAL_RELATIVE_ALT_INT, z=-11.0)
    assert not check_item(deep, 5, LIMITS).accepted
    assert check_item(deep, 5, MissionLimits(max_depth_m=12.0)).accepted
