"""Found by a probe: an item that does not fit MISSION_ITEM_INT, and the class behind it.

A float MISSION_ITEM whose x or y overflowed int32 used to be stored; computing the mission's
opaque id then raised at every poll and the vehicle went silent. Such items are refused now,
and any exception in one service is caught at its boundary: the heartbeat and the other
services go on, the fault is reported once (STATUSTEXT and `fault_reports`) and then counted.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.mission_items import MissionLimits, MissionResult, check_item
from autopilot.core.state import MissionItem
from autopilot.protocol.gcs import faults
from autopilot.protocol.gcs.faults import FaultLog
from autopilot.protocol.gcs.wire_extras import MissionAckExt
from tests.protocol.fakes import FakeGcs, FakeVehicle, Harness, extra_fields

LOITER_TIME = apm.MAV_CMD_NAV_LOITER_TIME
DELAY = apm.MAV_CMD_CONDITION_DELAY


def _acks(gcs: FakeGcs) -> list[int]:
    return [extra_fields(m, MissionAckExt)["type"] for m in gcs.received("MISSION_ACK")]


def _float_item(gcs: FakeGcs, frame: int, command: int, x: float, y: float,
                z: float = -0.5) -> object:
    return gcs.mav.mission_item_encode(1, 1, 0, frame, command, 1, 1, 5.0, 0, 0, 0, x, y, z, 0)


@pytest.mark.parametrize(("frame", "command", "x", "y", "result"), [
    (3, LOITER_TIME, 300.0, 0.0, MissionResult.INVALID_PARAM5_X),  # latitude 300 deg
    (3, LOITER_TIME, 0.0, -215.0, MissionResult.INVALID_PARAM6_Y),
    (apm.MAV_FRAME_MISSION, DELAY, 3e9, 0.0, MissionResult.INVALID_PARAM5_X),
    (apm.MAV_FRAME_MISSION, DELAY, 0.0, -3e9, MissionResult.INVALID_PARAM6_Y),
    (apm.MAV_FRAME_MISSION, DELAY, 2.0**31, 0.0, MissionResult.INVALID_PARAM5_X),
])
def test_float_item_beyond_int32_is_refused_and_the_vehicle_keeps_talking(
        frame: int, command: int, x: float, y: float, result: MissionResult) -> None:
    gcs = FakeGcs("mavproxy")
    h = Harness(gcs)
    kept = (MissionItem(0, 2, DELAY, 1, 1, 5.0, 0.0, 0.0, 0.0, 0, 0, 0.0),)
    h.vehicle.mission = kept
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 1, 0))
    h.send(gcs, _float_item(gcs, frame, command, x, y))
    assert _acks(gcs) == [result]
    assert h.vehicle.mission == kept
    gcs.clear()
    h.run_until(3.0)
    assert len(gcs.received("HEARTBEAT")) >= 3 and gcs.received("MISSION_CURRENT")
    assert h.endpoint.fault_reports() == []


def test_int32_edges_of_a_float_item_are_accepted() -> None:
    gcs = FakeGcs("mavproxy")
    h = Harness(gcs)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 1, 0))
    # float32 carries 2**31 - 128 exactly: the largest float32 below 2**31.
    h.send(gcs, _float_item(gcs, apm.MAV_FRAME_MISSION, DELAY, -(2.0**31), 2.0**31 - 128, 0.0))
    assert _acks(gcs) == [MissionResult.ACCEPTED]
    assert (h.vehicle.mission[0].x, h.vehicle.mission[0].y) == (-(2**31), 2**31 - 128)


class _BrokenVehicle(FakeVehicle):
    """mission_items() raises: the id of the stored mission cannot be computed."""

    broken: bool = False

    def mission_items(self) -> tuple[MissionItem, ...]:
        if self.broken:
            raise ValueError("probe: mission unreadable")
        return super().mission_items()


def test_a_failing_service_never_stops_the_heartbeat_or_the_others() -> None:
    gcs = FakeGcs("qgc")
    vehicle = _BrokenVehicle()
    h = Harness(gcs, vehicle=vehicle)
    vehicle.broken = True
    vehicle.mission_changes += 1
    h.run_until(130.0)
    beats = gcs.received("HEARTBEAT")
    assert len(beats) >= 130  # 1 Hz all along
    assert gcs.received("SYS_STATUS") and gcs.received("ATTITUDE")
    errors = [m.text for m in gcs.received("STATUSTEXT") if m.severity == apm.MAV_SEVERITY_ERROR]
    assert errors == ["internal error in mission id, logged"]  # once, not every poll
    reports = h.endpoint.fault_reports()
    assert reports[0].first and reports[0].where == "mission id"
    assert reports[0].error == "ValueError: probe: mission unreadable"
    assert isinstance(reports[0].exception, ValueError)
    repeats = [r for r in reports[1:] if r.where == "mission id"]
    assert repeats and all(not r.first for r in repeats)
    assert len(repeats) <= 130 / faults.REPEAT_REPORT_S + 1  # counts, not one line per poll
    assert sum(r.count for r in reports if r.where == "mission id") == repeats[-1].total
    # The other services still answer: a command, and a parameter read.
    gcs.clear()
    h.send(gcs, gcs.mav.command_long_encode(1, 1, apm.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                            1, 0, 0, 0, 0, 0, 0))
    assert gcs.received("COMMAND_ACK")[0].result == apm.MAV_RESULT_ACCEPTED
    h.send(gcs, gcs.mav.param_request_read_encode(1, 1, b"MAX_DEPTH", -1))
    assert gcs.received("PARAM_VALUE")[0].param_value == 10.0
    # A handler that raises drops only its message.
    h.send(gcs, gcs.mav.mission_request_list_encode(1, 1, 0))
    assert gcs.received("MISSION_COUNT") == []
    assert [r.where for r in h.endpoint.fault_reports() if r.first] == [
        "MISSION_REQUEST_LIST handler"]


def test_a_broken_item_in_the_core_cannot_silence_the_stream() -> None:
    """Even if an item beyond the wire ranges got into the core, MISSION_CURRENT's failure to
    pack stays its own."""
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.vehicle.mission = (MissionItem(0, 2, DELAY, 1, 1, 5.0, 0.0, 0.0, 0.0, 3_000_000_000, 0,
                                     0.0),)
    h.vehicle.mission_changes += 1
    h.run_until(5.0)
    assert len(gcs.received("HEARTBEAT")) >= 5
    assert gcs.received("MISSION_CURRENT")  # with mission_id 0: the id could not be computed
    h.send(gcs, gcs.mav.mission_request_int_encode(1, 1, 0, 0))  # cannot be packed
    assert gcs.received("MISSION_ITEM_INT") == []
    wheres = {r.where for r in h.endpoint.fault_reports() if r.first}
    assert wheres == {"mission id", "MISSION_ITEM_INT packing"}


def test_fault_log_counts_repeats_and_bounds_its_table() -> None:
    log = FaultLog()
    for i in range(3):
        log.guard("a", lambda: 1 / 0, None, float(i))
    first, = log.drain()
    assert first.first and first.count == 1 and first.error == "ZeroDivisionError: division by zero"
    log.poll(faults.REPEAT_REPORT_S + 1.0)
    repeat, = log.drain()
    assert (repeat.first, repeat.count, repeat.total) == (False, 2, 3)
    for i in range(3 * faults.MAX_DISTINCT):
        log.record(f"where {i}", ValueError(str(i)), 100.0)
    reports = log.drain()
    assert len(reports) == faults.MAX_DISTINCT  # the 64th key is the overflow bucket
    assert reports[-1].where == "(other faults)"
    assert log.total == 3 + 3 * faults.MAX_DISTINCT
    assert log.guard("ok", lambda: 7, None, 0.0) == 7


def test_nan_and_float32_overflow_in_a_stored_item_are_refused_by_the_core_rules() -> None:
    item = MissionItem(0, 2, DELAY, 1, 1, 5.0, 0.0, 0.0, 0.0, 0, 0, 0.0)
    limits = MissionLimits()
    assert check_item(item, 1, limits).accepted
    assert check_item(replace(item, param2=1e39), 1, limits).result is MissionResult.INVALID_PARAM2
    assert check_item(replace(item, z=-1e300), 1, limits).result is MissionResult.INVALID_PARAM7
    assert check_item(replace(item, seq=70_000), 1, limits).result is MissionResult.INVALID_SEQUENCE
    assert check_item(replace(item, frame=256), 1, limits).result is MissionResult.UNSUPPORTED_FRAME
    assert check_item(replace(item, param2=math.inf), 1, limits).accepted  # float32 has inf
