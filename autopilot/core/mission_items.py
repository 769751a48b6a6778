"""Which mission items the vehicle accepts at upload, and the precise MAVLink refusal otherwise.

Setpoint missions (DESIGN.md section 6, issue 6) use ordinary MAVLink mission items so that
every ground station can carry them. This module decides, item by item and before the old
mission is replaced, whether an uploaded item is one the executor can run; everything else is
refused here with the MAV_MISSION_RESULT a ground station shows to its user (MAVSDK maps them
to Unsupported, UnsupportedFrame, InvalidParam ...), never at run time.

Accepted commands (ids from common.xml and ardupilotmega.xml; numbers repeated here so the core
does not import pymavlink, and pinned against the dialect in the tests):

- NAV_CONTINUE_AND_CHANGE_ALT (30), frames GLOBAL_RELATIVE_ALT (3, 6): p1 in {0, 1, 2};
  0 <= -z <= max depth.
- NAV_LOITER_TIME (19), frames 3, 6: 0 <= p1 <= max duration; depth as above.
- CONDITION_DELAY (112), non-positional: 0 <= p1 <= max duration.
- NAV_ATTITUDE_TIME (42703), non-positional: 0 < p1 <= max duration; abs(p2) and abs(p3)
  <= max angle; abs(x) <= max climb rate. x carries param5, the climb rate, which
  MISSION_ITEM_INT can only send as an integer: this project puts it in mm/s (up positive),
  not MAVLink's m/s, so that a glider's few cm/s survive (docs/operator.md).
- CONDITION_YAW (115), non-positional: 0 <= p1 < 360; p2 >= 0; p3 in {-1, 0, 1}; p4 in {0, 1}.
- DO_CHANGE_SPEED (178), non-positional: p1 in 0..3; p2 = -1, -2 or 0..max speed;
  p3 = -1 or 0..100.
- DO_JUMP (177), non-positional: p1 an integer seq inside the mission other than the item's
  own; p2 an integer >= -1.

Depth is -z with the home at the surface (ArduSub's convention, relative_alt = -depth).
Latitude and longitude of NAV_LOITER_TIME are ignored: the vehicle has no position fix.
"Non-positional" frames are MAV_FRAME_MISSION (2), which QGroundControl uses for such items,
and the global frames 0, 3, 5, 6, which other planners (Mission Planner, hand-written WPL
files) put on every line; for these items the frame carries no meaning. Local frames, body
frames and terrain frames are refused with UNSUPPORTED_FRAME. A NaN anywhere it is read is
refused as that parameter; `current` and `autocontinue` must be 0 or 1 (MAV_MISSION_INVALID).

Before any of that, every field must fit its MISSION_ITEM_INT wire type (`WIRE_RANGES`: seq and
command uint16, frame uint8, x and y int32, params and z float32), whichever way the item came
in (the float MISSION_ITEM, a stored mission.json): an item that does not could never be sent
back, nor hashed into the mission's opaque id.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.core.state import MissionItem


class MissionResult(enum.IntEnum):
    """MAVLink's MAV_MISSION_RESULT numbers."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


class MissionCommand(enum.IntEnum):
    """The MAV_CMD ids a ReefGlider mission may contain."""

    NAV_LOITER_TIME = 19
    NAV_CONTINUE_AND_CHANGE_ALT = 30
    CONDITION_DELAY = 112
    CONDITION_YAW = 115
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    NAV_ATTITUDE_TIME = 42703


class Frame(enum.IntEnum):
    """The MAV_FRAME ids accepted for some item."""

    GLOBAL = 0
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6


DEPTH_FRAMES: frozenset[int] = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})
NON_POSITIONAL_FRAMES: frozenset[int] = frozenset(
    {Frame.MISSION, Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_INT,
     Frame.GLOBAL_RELATIVE_ALT_INT}
)
GLOBAL_FRAMES: frozenset[int] = frozenset(
    {Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_INT, Frame.GLOBAL_RELATIVE_ALT_INT}
)

MM_PER_M = 1000.0

MISSION_CAPACITY = 512
"""Most items a stored mission may hold (a MISSION_COUNT above it gets NO_SPACE)."""

_INT32 = (-(2**31), 2**31 - 1)
_FLOAT32_MAX = 3.4028234663852886e38

WIRE_RANGES: dict[str, tuple[int, int, MissionResult]] = {
    "seq": (0, 2**16 - 1, MissionResult.INVALID_SEQUENCE),
    "frame": (0, 2**8 - 1, MissionResult.UNSUPPORTED_FRAME),
    "command": (0, 2**16 - 1, MissionResult.UNSUPPORTED),
    "current": (0, 2**8 - 1, MissionResult.INVALID),
    "autocontinue": (0, 2**8 - 1, MissionResult.INVALID),
    "x": (*_INT32, MissionResult.INVALID_PARAM5_X),
    "y": (*_INT32, MissionResult.INVALID_PARAM6_Y),
}
"""MissionItem's integer fields: MISSION_ITEM_INT's range, and the refusal outside it."""

FLOAT_FIELDS: dict[str, MissionResult] = {
    "param1": MissionResult.INVALID_PARAM1,
    "param2": MissionResult.INVALID_PARAM2,
    "param3": MissionResult.INVALID_PARAM3,
    "param4": MissionResult.INVALID_PARAM4,
    "z": MissionResult.INVALID_PARAM7,
}
"""MissionItem's float32 fields and the refusal of a finite value beyond float32's range."""


@dataclass(frozen=True, slots=True)
class MissionLimits:
    """Ranges an uploaded item is checked against.

    Attributes:
        max_depth_m: deepest depth target in m (the MAX_DEPTH parameter; hull rated ~12 m).
        max_angle_deg: largest roll or pitch target magnitude in degrees (ANGLE_MAX).
        max_duration_s: longest hold or delay in s.
        max_climb_rate_m_s: largest NAV_ATTITUDE_TIME climb-rate magnitude in m/s.
        max_speed_m_s: largest DO_CHANGE_SPEED speed in m/s.
    """

    max_depth_m: float = 12.0
    max_angle_deg: float = 45.0
    max_duration_s: float = 86_400.0
    max_climb_rate_m_s: float = 1.0
    max_speed_m_s: float = 2.0

    @classmethod
    def from_params(cls, value: Callable[[str], float | None]) -> MissionLimits:
        """The limits with MAX_DEPTH and ANGLE_MAX read through `value` (None: default)."""
        default = cls()
        depth, angle = value("MAX_DEPTH"), value("ANGLE_MAX")
        return cls(max_depth_m=default.max_depth_m if depth is None else depth,
                   max_angle_deg=default.max_angle_deg if angle is None else angle)


@dataclass(frozen=True, slots=True)
class ItemCheck:
    """The verdict on one item: ACCEPTED, or the MAV_MISSION_RESULT and a reason."""

    result: MissionResult
    reason: str = ""

    @property
    def accepted(self) -> bool:
        """True when the item may be stored."""
        return self.result is MissionResult.ACCEPTED


_OK = ItemCheck(MissionResult.ACCEPTED)


def check_wire_ranges(item: MissionItem) -> ItemCheck:
    """ACCEPTED when every field of `item` fits its MISSION_ITEM_INT wire type."""
    for name, (low, high, result) in WIRE_RANGES.items():
        value = getattr(item, name)
        if not low <= value <= high:
            return ItemCheck(result, f"item {item.seq}: {name} {value} outside {low}..{high}")
    for name, result in FLOAT_FIELDS.items():
        value = getattr(item, name)
        if math.isfinite(value) and abs(value) > _FLOAT32_MAX:
            return ItemCheck(result, f"item {item.seq}: {name} {value:g} beyond float32")
    return _OK


def _in(value: float, low: float, high: float) -> bool:
    return not math.isnan(value) and low <= value <= high


def _is_one_of(value: float, allowed: tuple[float, ...]) -> bool:
    return not math.isnan(value) and value in allowed


def _is_integer(value: float) -> bool:
    return math.isfinite(value) and value == math.floor(value)


def _depth_check(item: MissionItem, limits: MissionLimits) -> ItemCheck:
    depth_m = -item.z
    if not _in(depth_m, 0.0, limits.max_depth_m):
        return ItemCheck(
            MissionResult.INVALID_PARAM7,
            f"item {item.seq}: depth {depth_m:g} m outside 0..{limits.max_depth_m:g} m",
        )
    return _OK


def _check_change_alt(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    if not _is_one_of(item.param1, (0.0, 1.0, 2.0)):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: param1 {item.param1:g} must be 0, 1 or 2")
    return _depth_check(item, limits)


def _check_loiter_time(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    if not _in(item.param1, 0.0, limits.max_duration_s):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: hold time {item.param1:g} s outside "
                         f"0..{limits.max_duration_s:g} s")
    return _depth_check(item, limits)


def _check_delay(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    if not _in(item.param1, 0.0, limits.max_duration_s):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: delay {item.param1:g} s outside "
                         f"0..{limits.max_duration_s:g} s")
    return _OK


def _check_attitude_time(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    if not (_in(item.param1, 0.0, limits.max_duration_s) and item.param1 > 0.0):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: hold time {item.param1:g} s outside "
                         f"(0, {limits.max_duration_s:g}] s")
    angle = limits.max_angle_deg
    for result, name, value in (
        (MissionResult.INVALID_PARAM2, "roll", item.param2),
        (MissionResult.INVALID_PARAM3, "pitch", item.param3),
    ):
        if not _in(value, -angle, angle):
            return ItemCheck(result, f"item {item.seq}: {name} {value:g} deg outside "
                                     f"-{angle:g}..{angle:g} deg")
    if abs(item.x) > limits.max_climb_rate_m_s * MM_PER_M:
        return ItemCheck(MissionResult.INVALID_PARAM5_X,
                         f"item {item.seq}: climb rate {item.x} mm/s beyond "
                         f"{limits.max_climb_rate_m_s * MM_PER_M:g} mm/s")
    return _OK


def _check_yaw(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    checks = (
        (MissionResult.INVALID_PARAM1, "heading", not (_in(item.param1, 0.0, 360.0)
                                                       and item.param1 < 360.0), "0..<360 deg"),
        (MissionResult.INVALID_PARAM2, "rate", not _in(item.param2, 0.0, math.inf), ">= 0 deg/s"),
        (MissionResult.INVALID_PARAM3, "direction",
         not _is_one_of(item.param3, (-1.0, 0.0, 1.0)), "-1, 0 or 1"),
        (MissionResult.INVALID_PARAM4, "relative", not _is_one_of(item.param4, (0.0, 1.0)),
         "0 or 1"),
    )
    for result, name, bad, allowed in checks:
        if bad:
            return ItemCheck(result, f"item {item.seq}: CONDITION_YAW {name} must be {allowed}")
    return _OK


def _check_change_speed(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    if not _is_one_of(item.param1, (0.0, 1.0, 2.0, 3.0)):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: speed type {item.param1:g} must be 0..3")
    if not (_is_one_of(item.param2, (-1.0, -2.0)) or _in(item.param2, 0.0, limits.max_speed_m_s)):
        return ItemCheck(MissionResult.INVALID_PARAM2,
                         f"item {item.seq}: speed {item.param2:g} m/s must be -1, -2 or "
                         f"0..{limits.max_speed_m_s:g}")
    if not (_is_one_of(item.param3, (-1.0,)) or _in(item.param3, 0.0, 100.0)):
        return ItemCheck(MissionResult.INVALID_PARAM3,
                         f"item {item.seq}: throttle {item.param3:g} % must be -1 or 0..100")
    return _OK


def _check_jump(item: MissionItem, limits: MissionLimits, count: int) -> ItemCheck:
    target = item.param1
    if not (_is_integer(target) and 0 <= target < count and int(target) != item.seq):
        return ItemCheck(MissionResult.INVALID_PARAM1,
                         f"item {item.seq}: jump target {target:g} must be another item "
                         f"0..{count - 1}")
    if not (_is_integer(item.param2) and item.param2 >= -1.0):
        return ItemCheck(MissionResult.INVALID_PARAM2,
                         f"item {item.seq}: repeat count {item.param2:g} must be an integer >= -1")
    return _OK


_Checker = Callable[[MissionItem, MissionLimits, int], ItemCheck]

_RULES: dict[int, tuple[frozenset[int], _Checker]] = {
    MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT: (DEPTH_FRAMES, _check_change_alt),
    MissionCommand.NAV_LOITER_TIME: (DEPTH_FRAMES, _check_loiter_time),
    MissionCommand.CONDITION_DELAY: (NON_POSITIONAL_FRAMES, _check_delay),
    MissionCommand.NAV_ATTITUDE_TIME: (NON_POSITIONAL_FRAMES, _check_attitude_time),
    MissionCommand.CONDITION_YAW: (NON_POSITIONAL_FRAMES, _check_yaw),
    MissionCommand.DO_CHANGE_SPEED: (NON_POSITIONAL_FRAMES, _check_change_speed),
    MissionCommand.DO_JUMP: (NON_POSITIONAL_FRAMES, _check_jump),
}


def check_item(item: MissionItem, count: int, limits: MissionLimits) -> ItemCheck:
    """Decide whether `item` may be part of a mission of `count` items.

    Args:
        item: the item as uploaded (x and y already in MissionItem's integer form).
        count: number of items in the mission being uploaded (DO_JUMP targets must lie inside).
        limits: ranges to check against.

    Returns:
        ACCEPTED, or the MAV_MISSION_RESULT a ground station expects and a readable reason.
    """
    wire = check_wire_ranges(item)
    if not wire.accepted:
        return wire
    rule = _RULES.get(item.command)
    if rule is None:
        return ItemCheck(MissionResult.UNSUPPORTED,
                         f"item {item.seq}: command {item.command} is not supported")
    frames, checker = rule
    if item.frame not in frames:
        return ItemCheck(MissionResult.UNSUPPORTED_FRAME,
                         f"item {item.seq}: frame {item.frame} not accepted for command "
                         f"{MissionCommand(item.command).name}")
    if item.current not in (0, 1) or item.autocontinue not in (0, 1):
        return ItemCheck(MissionResult.INVALID,
                         f"item {item.seq}: current and autocontinue must be 0 or 1")
    return checker(item, limits, count)


def check_mission(items: tuple[MissionItem, ...], limits: MissionLimits) -> ItemCheck:
    """Decide whether `items` may be stored as a whole mission (a mission read from a file
    gets the same checks as one uploaded item by item): at most MISSION_CAPACITY items, each
    item's seq its index, every item accepted by `check_item`."""
    if len(items) > MISSION_CAPACITY:
        return ItemCheck(MissionResult.NO_SPACE,
                         f"mission of {len(items)} items: at most {MISSION_CAPACITY}")
    for index, item in enumerate(items):
        if item.seq != index:
            return ItemCheck(MissionResult.INVALID_SEQUENCE,
                             f"item {index}: seq {item.seq} out of order")
        check = check_item(item, len(items), limits)
        if not check.accepted:
            return check
    return _OK
