"""The mission protocol at the pymavlink level: upload, download, clear, the awkward cases."""

from __future__ import annotations

import itertools
import struct
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.mission_items import MISSION_CAPACITY, MissionLimits, MissionResult
from autopilot.core.state import MissionItem, Mode
from autopilot.errors import LocalLinkError
from autopilot.protocol.gcs.mission_service import (
    FINAL_ACK_MEMORY_S,
    FIRST_REQUEST_TIMEOUT_S,
    ITEM_TIMEOUT_S,
    MAX_RETRIES,
    TRANSITIONS,
    MissionService,
    UploadInput,
    UploadState,
    _Event,
    mission_opaque_id,
)
from autopilot.protocol.gcs.routing import Outbox, Partner
from autopilot.protocol.gcs.wire_extras import MissionAckExt, MissionCountExt, MissionCurrentExt
from gcs_scripts.formats import read_mission
from tests.protocol.fakes import FakeGcs, FakeVehicle, Harness, extra_fields, fake_position

CHANGE_ALT, LOITER_TIME, DELAY, YAW, JUMP, SPEED, ATT_TIME = 30, 19, 112, 115, 177, 178, 42703
REL_ALT_INT, MISSION_FRAME = 6, 2


def f32(value: float) -> float:
    """`value` as MAVLink's float fields carry it."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def setpoint_mission(n: int = 6) -> list[MissionItem]:
    """n items of the paper's depth-hold kind (change depth, hold, attitude hold ...), with
    values exactly representable in float32 so that what comes back compares equal."""
    pattern = [
        (REL_ALT_INT, CHANGE_ALT, (0.0, 0.0, 0.0, 0.0), 0, 0, -0.17),
        (MISSION_FRAME, DELAY, (30.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
        (REL_ALT_INT, LOITER_TIME, (20.0, 0.0, 0.0, 0.0), 0, 0, -0.58),
        (MISSION_FRAME, ATT_TIME, (10.0, 5.0, -15.0, 0.0), 0, 0, 0.0),
        (MISSION_FRAME, YAW, (90.0, 5.0, 1.0, 0.0), 0, 0, 0.0),
        (MISSION_FRAME, SPEED, (0.0, 0.2, -1.0, 0.0), 0, 0, 0.0),
    ]
    items = []
    for seq in range(n):
        frame, command, (p1, p2, p3, p4), x, y, z = pattern[seq % len(pattern)]
        items.append(MissionItem(seq, frame, command, int(seq == 0), 1, f32(p1), f32(p2),
                                 f32(p3), f32(p4), x, y, f32(z)))
    return items


def item_int(gcs: FakeGcs, item: MissionItem, mission_type: int = 0) -> Any:
    return gcs.mav.mission_item_int_encode(
        1, 1, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, mission_type)


def requests(gcs: FakeGcs) -> list[int]:
    return [m.seq for m in gcs.received("MISSION_REQUEST_INT")]


def acks(gcs: FakeGcs) -> list[dict[str, Any]]:
    return [extra_fields(m, MissionAckExt) for m in gcs.received("MISSION_ACK")]


def upload(h: Harness, gcs: FakeGcs, items: list[MissionItem]) -> None:
    """Answer every MISSION_REQUEST_INT the way QGroundControl does, until the ACK."""
    gcs.clear()
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, len(items), 0))
    answered = 0
    while not gcs.received("MISSION_ACK") and answered < 10 * len(items):
        pending = requests(gcs)[answered:]
        assert pending, "vehicle stopped requesting"
        for seq in pending:
            h.send(gcs, item_int(gcs, items[seq]))
            answered += 1


def test_upload_with_mission_request_int_and_final_ack_with_opaque_id() -> None:
    gcs = FakeGcs("qgc", system_id=255, component_id=190)
    h = Harness(gcs)
    items = setpoint_mission(6)
    upload(h, gcs, items)
    assert requests(gcs) == [0, 1, 2, 3, 4, 5]
    request = gcs.received("MISSION_REQUEST_INT")[0]
    assert (request.target_system, request.target_component, request.mission_type) == (255, 190, 0)
    assert gcs.received("MISSION_REQUEST") == []  # never the non-INT request (MAVSDK NAKs it)
    [ack] = acks(gcs)
    assert ack["type"] == MissionResult.ACCEPTED and ack["mission_type"] == 0
    assert ack["opaque_id"] == mission_opaque_id(tuple(items)) != 0
    assert (ack["target_system"], ack["target_component"]) == (255, 190)
    assert repr(h.vehicle.mission) == repr(tuple(items))  # NaN (a heading left alone) too


def test_download_in_any_order_with_count_and_opaque_id() -> None:
    gcs = FakeGcs("mavproxy", system_id=255, component_id=230)
    h = Harness(gcs)
    items = setpoint_mission(6)
    h.vehicle.mission = tuple(items)
    h.send(gcs, gcs.mav.mission_request_list_encode(1, 1, 0))
    count = extra_fields(gcs.received("MISSION_COUNT")[0], MissionCountExt)
    assert count["count"] == 6 and count["opaque_id"] == mission_opaque_id(tuple(items))
    assert (count["target_system"], count["target_component"]) == (255, 230)
    for seq in (4, 0, 2, 5, 1, 3, 3):  # pipelined, out of order, one repeated
        h.send(gcs, gcs.mav.mission_request_int_encode(1, 1, seq, 0))
    got = gcs.received("MISSION_ITEM_INT")
    assert [m.seq for m in got] == [4, 0, 2, 5, 1, 3, 3]
    by_seq = {m.seq: m for m in got}
    for item in items:
        m = by_seq[item.seq]
        assert (m.frame, m.command, m.current, m.autocontinue, m.x, m.y, m.mission_type) == (
            item.frame, item.command, item.current, item.autocontinue, item.x, item.y, 0)
        assert [m.param1, m.param2, m.param3, m.param4] == pytest.approx(
            [item.param1, item.param2, item.param3, item.param4])
        assert m.z == pytest.approx(item.z)
        assert (m.target_system, m.target_component) == (255, 230)
    h.send(gcs, gcs.mav.mission_ack_encode(1, 1, 0, 0))  # end of download: no reply
    assert gcs.received("MISSION_ACK") == []


def test_mission_request_from_old_clients_is_answered_with_item_int() -> None:
    gcs = FakeGcs("old")
    h = Harness(gcs)
    h.vehicle.mission = tuple(setpoint_mission(2))
    h.send(gcs, gcs.mav.mission_request_encode(1, 1, 1, 0))
    assert [m.seq for m in gcs.received("MISSION_ITEM_INT")] == [1]
    assert gcs.received("MISSION_ITEM") == []


def test_empty_mission_downloads_as_count_zero_and_bad_seq_is_invalid_sequence() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.send(gcs, gcs.mav.mission_request_list_encode(1, 1, 0))
    assert gcs.received("MISSION_COUNT")[0].count == 0
    assert gcs.received("MISSION_ACK") == []
    h.send(gcs, gcs.mav.mission_request_int_encode(1, 1, 0, 0))
    assert acks(gcs)[0]["type"] == MissionResult.INVALID_SEQUENCE


def test_dropped_request_is_re_requested_at_the_timeouts_then_cancelled() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    items = setpoint_mission(3)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert requests(gcs) == [0]
    h.run_until(FIRST_REQUEST_TIMEOUT_S - 0.01)
    assert requests(gcs) == [0]
    h.run_until(FIRST_REQUEST_TIMEOUT_S + 0.001)
    assert requests(gcs) == [0, 0]  # the first request was "lost": asked again
    h.send(gcs, item_int(gcs, items[0]))
    assert requests(gcs) == [0, 0, 1]
    start = h.now
    h.run_until(start + ITEM_TIMEOUT_S + 0.001)
    assert requests(gcs) == [0, 0, 1, 1]
    h.run_until(start + (MAX_RETRIES + 1) * ITEM_TIMEOUT_S + 0.01)
    assert requests(gcs) == [0, 0] + [1] * (MAX_RETRIES + 1)
    assert [a["type"] for a in acks(gcs)] == [MissionResult.OPERATION_CANCELLED]
    assert h.vehicle.mission == ()  # nothing half-stored
    h.run_until(h.now + 5.0)
    assert len(requests(gcs)) == 2 + MAX_RETRIES + 1  # and the timer is gone


def test_out_of_sequence_items_are_dropped_and_the_expected_one_requested() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    items = setpoint_mission(4)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 4, 0))
    h.send(gcs, item_int(gcs, items[0]))
    h.send(gcs, item_int(gcs, items[2]))  # skips 1
    h.send(gcs, item_int(gcs, items[0]))  # late duplicate
    assert requests(gcs) == [0, 1, 1, 1]
    assert gcs.received("MISSION_ACK") == []  # no spurious errors
    for seq in (1, 2, 3):
        h.send(gcs, item_int(gcs, items[seq]))
    assert [a["type"] for a in acks(gcs)] == [MissionResult.ACCEPTED]
    assert repr(h.vehicle.mission) == repr(tuple(items))  # NaN (a heading left alone) too


def test_second_gcs_starting_an_upload_mid_way_is_denied_and_first_completes() -> None:
    a, b = FakeGcs("a", system_id=255, component_id=190), FakeGcs("b", system_id=245)
    h = Harness(a, b)
    items_a, items_b = setpoint_mission(3), setpoint_mission(2)
    h.send(a, a.mav.mission_count_encode(1, 1, 3, 0))
    h.send(a, item_int(a, items_a[0]))
    h.send(b, b.mav.mission_count_encode(1, 1, 2, 0))
    assert [x["type"] for x in acks(b)] == [MissionResult.DENIED]
    assert requests(b) == []
    h.send(b, item_int(b, items_b[1]))  # b's stray item changes nothing
    h.send(b, b.mav.mission_clear_all_encode(1, 1, 0))
    assert [x["type"] for x in acks(b)] == [MissionResult.DENIED] * 2
    for seq in (1, 2):
        h.send(a, item_int(a, items_a[seq]))
    assert requests(a) == [0, 1, 2]
    assert [x["type"] for x in acks(a)] == [MissionResult.ACCEPTED]
    assert h.vehicle.mission == tuple(items_a)
    upload(h, b, items_b)  # and b can upload afterwards
    assert [x["type"] for x in acks(b)] == [MissionResult.ACCEPTED]
    assert h.vehicle.mission == tuple(items_b)


def test_new_count_from_the_same_partner_restarts() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    items = setpoint_mission(2)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 5, 0))
    h.send(gcs, item_int(gcs, setpoint_mission(5)[0]))
    upload(h, gcs, items)
    assert repr(h.vehicle.mission) == repr(tuple(items))  # NaN (a heading left alone) too


def test_count_over_capacity_is_no_space_and_old_mission_kept() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    old = tuple(setpoint_mission(2))
    h.vehicle.mission = old
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, MISSION_CAPACITY + 1, 0))
    assert [a["type"] for a in acks(gcs)] == [MissionResult.NO_SPACE]
    assert requests(gcs) == [] and h.vehicle.mission == old


@pytest.mark.parametrize(("change", "result"), [
    ({"command": 16}, MissionResult.UNSUPPORTED),  # NAV_WAYPOINT: needs a position fix
    ({"command": 21}, MissionResult.UNSUPPORTED),  # NAV_LAND
    ({"frame": 1}, MissionResult.UNSUPPORTED_FRAME),  # LOCAL_NED for a depth change
    ({"frame": 11}, MissionResult.UNSUPPORTED_FRAME),  # terrain
    ({"z": -20.0}, MissionResult.INVALID_PARAM7),  # 20 m: deeper than MAX_DEPTH
    ({"z": 0.5}, MissionResult.INVALID_PARAM7),  # above the surface
    ({"param1": 3.0}, MissionResult.INVALID_PARAM1),
    ({"param1": float("nan")}, MissionResult.INVALID_PARAM1),
    ({"autocontinue": 2}, MissionResult.INVALID),
])
def test_refused_item_keeps_the_old_mission(change: dict[str, Any],
                                            result: MissionResult) -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    old = tuple(setpoint_mission(3))
    h.vehicle.mission = old
    new = setpoint_mission(3)
    new[0] = replace(new[0], **change)  # item 0 is a NAV_CONTINUE_AND_CHANGE_ALT
    upload(h, gcs, new)
    assert [a["type"] for a in acks(gcs)] == [result]
    assert requests(gcs) == [0]
    assert h.vehicle.mission == old
    assert gcs.received("STATUSTEXT")[0].text.startswith("item 0")


def test_core_refusing_the_mission_is_denied() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.vehicle.mission_refusal = "mission running"
    upload(h, gcs, setpoint_mission(2))
    assert [a["type"] for a in acks(gcs)] == [MissionResult.DENIED]
    assert gcs.received("STATUSTEXT")[-1].text == "mission running"


def test_lost_final_ack_is_resent_for_a_repeated_last_item_only() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    items = setpoint_mission(3)
    upload(h, gcs, items)
    h.send(gcs, item_int(gcs, items[2]))  # GCS did not get the ACK: sends the last item again
    first, again = acks(gcs)
    assert first == again and again["type"] == MissionResult.ACCEPTED
    h.send(gcs, item_int(gcs, items[1]))  # an older duplicate: nothing
    assert len(acks(gcs)) == 2
    h.run_until(h.now + FINAL_ACK_MEMORY_S + 0.01)
    h.send(gcs, item_int(gcs, items[2]))  # too late: nothing
    assert len(acks(gcs)) == 2
    assert h.vehicle.mission_changes == 1


def test_float_mission_item_is_accepted_and_global_xy_scaled() -> None:
    gcs = FakeGcs("mavproxy")
    h = Harness(gcs)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 2, 0))
    h.send(gcs, gcs.mav.mission_item_encode(1, 1, 0, 3, LOITER_TIME, 1, 1, 5.0, 0, 0, 0,
                                            -17.5, 146.25, -0.5, 0))
    h.send(gcs, gcs.mav.mission_item_encode(1, 1, 1, MISSION_FRAME, ATT_TIME, 0, 1, 5.0, 1.0,
                                            2.0, 0, 0.5, 0, 0, 0))
    assert [a["type"] for a in acks(gcs)] == [MissionResult.INVALID_PARAM5_X]  # 0.5 m/s: not int
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 1, 0))
    h.send(gcs, gcs.mav.mission_item_encode(1, 1, 0, 3, LOITER_TIME, 1, 1, 5.0, 0, 0, 0,
                                            -17.5, 146.25, -0.5, 0))
    assert acks(gcs)[-1]["type"] == MissionResult.ACCEPTED
    stored = h.vehicle.mission[0]
    assert (stored.x, stored.y, stored.frame) == (-175_000_000, 1_462_500_000, 3)


def test_count_zero_and_clear_all_clear_with_accepted() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.vehicle.mission = tuple(setpoint_mission(2))
    h.send(gcs, gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert acks(gcs)[-1]["type"] == MissionResult.ACCEPTED and h.vehicle.mission == ()
    h.vehicle.mission = tuple(setpoint_mission(2))
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 0, 0))
    assert acks(gcs)[-1]["type"] == MissionResult.ACCEPTED and h.vehicle.mission == ()
    h.vehicle.mission = tuple(setpoint_mission(2))
    h.send(gcs, gcs.mav.mission_clear_all_encode(1, 1, 255))  # MAV_MISSION_TYPE_ALL
    assert acks(gcs)[-1] | {"opaque_id": 0} == {
        "target_system": 255, "target_component": 190, "type": 0, "mission_type": 255,
        "opaque_id": 0}
    assert h.vehicle.mission == ()


@pytest.mark.parametrize("mission_type", [1, 2])
def test_fence_and_rally_are_empty_and_uploads_unsupported(mission_type: int) -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.send(gcs, gcs.mav.mission_request_list_encode(1, 1, mission_type))
    count = gcs.received("MISSION_COUNT")[0]
    assert (count.count, count.mission_type) == (0, mission_type)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 3, mission_type))
    h.send(gcs, gcs.mav.mission_request_int_encode(1, 1, 0, mission_type))
    h.send(gcs, gcs.mav.mission_clear_all_encode(1, 1, mission_type))
    assert [(a["type"], a["mission_type"]) for a in acks(gcs)] == [
        (MissionResult.UNSUPPORTED, mission_type), (MissionResult.UNSUPPORTED, mission_type),
        (MissionResult.ACCEPTED, mission_type)]
    assert requests(gcs) == []


def test_mission_set_current_message_and_item_reached_and_current_on_change() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    items = setpoint_mission(4)
    upload(h, gcs, items)
    h.run_until(0.1)
    gcs.clear()
    h.send(gcs, gcs.mav.mission_set_current_encode(1, 1, 2))
    h.run_until(0.15)
    current = [extra_fields(m, MissionCurrentExt) for m in gcs.received("MISSION_CURRENT")]
    assert [c["seq"] for c in current] == [2]
    assert current[0]["total"] == 4 and current[0]["mission_id"] == mission_opaque_id(
        tuple(items))
    h.send(gcs, gcs.mav.mission_set_current_encode(1, 1, 9))
    assert gcs.received("STATUSTEXT")[-1].text == "no item 9"
    h.vehicle.reached = [0, 1]
    h.run_until(0.2)
    assert [m.seq for m in gcs.received("MISSION_ITEM_REACHED")] == [0, 1]


def test_mission_current_reports_a_new_upload_at_once() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.run_until(0.1)
    upload(h, gcs, setpoint_mission(2))
    h.run_until(0.15)
    [current] = [extra_fields(m, MissionCurrentExt) for m in gcs.received("MISSION_CURRENT")]
    assert current["total"] == 2
    assert current["mission_state"] == apm.MISSION_STATE_NOT_STARTED


def test_removed_channel_ends_its_upload_silently() -> None:
    a, b = FakeGcs("a"), FakeGcs("b", system_id=245)
    h = Harness(a, b)
    h.send(a, a.mav.mission_count_encode(1, 1, 3, 0))
    h.endpoint.remove_channel("a")
    upload(h, b, setpoint_mission(2))
    assert [x["type"] for x in acks(b)] == [MissionResult.ACCEPTED]


# The state machine table, pair by pair (STYLE.md rule 3).

PAIRS = list(itertools.product(UploadState, UploadInput))
_IDLE_UNREACHABLE = {UploadInput.TIMEOUT, UploadInput.COUNT_OTHER, UploadInput.ITEM_OTHER,
                     UploadInput.CLEAR_ALL_OTHER, UploadInput.CANCEL_OTHER}


@pytest.mark.parametrize(("state", "kind"), PAIRS)
def test_transition_table_covers_every_reachable_pair(state: UploadState,
                                                      kind: UploadInput) -> None:
    reachable = not (state is UploadState.IDLE and kind in _IDLE_UNREACHABLE)
    assert ((state, kind) in TRANSITIONS) == reachable


def test_a_missing_pair_is_a_local_error() -> None:
    service = MissionService(FakeVehicle(), Outbox(), lambda partner, text: None, MissionLimits)
    with pytest.raises(LocalLinkError):
        service._dispatch(UploadInput.TIMEOUT, _Event(Partner("x", 255, 190), 0.0))


def test_cancel_from_the_owner_ends_the_upload() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 3, 0))
    h.send(gcs, gcs.mav.mission_ack_encode(1, 1, MissionResult.OPERATION_CANCELLED, 0))
    h.run_until(5.0)
    assert requests(gcs) == [0]  # no more re-requests


@pytest.mark.parametrize("bytewise", [False, True])
def test_upload_fed_byte_by_byte_gives_the_same_result(bytewise: bool) -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    h.bytewise = bytewise
    items = setpoint_mission(5)
    upload(h, gcs, items)
    assert repr(h.vehicle.mission) == repr(tuple(items))  # NaN (a heading left alone) too
    assert acks(gcs)[0]["opaque_id"] == mission_opaque_id(tuple(items))


def test_start_mission_after_upload_switches_to_auto() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    upload(h, gcs, setpoint_mission(2))
    h.send(gcs, gcs.mav.command_long_encode(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
    assert h.vehicle.current.mode is Mode.AUTO


MISSION_FILES = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.*"))


@pytest.mark.parametrize("path", MISSION_FILES, ids=lambda p: p.name)
def test_the_projects_mission_files_upload_and_download_unchanged(path: Path) -> None:
    file_items = read_mission(path)
    items = [MissionItem(i.seq, i.frame, i.command, i.current, i.autocontinue, f32(i.param1),
                         f32(i.param2), f32(i.param3), f32(i.param4), i.x, i.y, f32(i.z))
             for i in file_items]
    gcs = FakeGcs("operator")
    h = Harness(gcs)
    h.vehicle.current = replace(h.vehicle.current, position=fake_position(None))  # navigation
    upload(h, gcs, items)
    assert [a["type"] for a in acks(gcs)] == [MissionResult.ACCEPTED]
    assert repr(h.vehicle.mission) == repr(tuple(items))  # NaN (a heading left alone) too
