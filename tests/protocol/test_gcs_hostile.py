"""Hostile and broken input at the ground-station endpoint (issue 14, item 2).

Property tests (hypothesis, short runs here; `make fuzz` runs the coverage-guided harness in
bench/fuzz_gcs.py much longer): every message id the endpoint handles, with every field drawn
from its whole wire range (NaN and infinities in floats, any bytes in strings), addressed to
this vehicle. Invariants: nothing escapes, no service raises (no fault report), every command
gets exactly one COMMAND_ACK, and the next valid message is handled. Also: frames corrupted
byte by byte change nothing; a thousand ground stations' worth of system ids leave every
per-partner table bounded, and expiring; oversized and truncated uploads are refused cleanly.
"""

from __future__ import annotations

from typing import Any

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.mission_items import MISSION_CAPACITY, MissionResult
from autopilot.protocol import gcs_endpoint
from autopilot.protocol.gcs import commands, mission_service, params_service, routing
from autopilot.protocol.gcs.wire_extras import MissionAckExt
from tests.protocol.fakes import FakeGcs, Harness, extra_fields

FUZZ = settings(max_examples=30, derandomize=True, deadline=None,
                phases=[Phase.explicit, Phase.reuse, Phase.generate],  # no long shrinking
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
HANDLED = sorted(set(gcs_endpoint._HANDLERS) - {apm.MAVLINK_MSG_ID_SETUP_SIGNING})
"""SETUP_SIGNING is left out: a random key turns signing on, and then the unsigned follow-up is
rightly refused (test_gcs_signing covers it)."""
_INT_RANGES = {"int8_t": (-2**7, 2**7 - 1), "uint8_t": (0, 2**8 - 1),
               "int16_t": (-2**15, 2**15 - 1), "uint16_t": (0, 2**16 - 1),
               "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
               "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}
_OURS = {"target_system": st.sampled_from([0, 1]), "target": st.sampled_from([0, 1]),
         "target_component": st.sampled_from([0, 1])}


def _field(kind: str, length: int) -> st.SearchStrategy[Any]:
    if kind == "char":
        return st.binary(max_size=max(length, 1))
    if kind in ("float", "double"):
        scalar: st.SearchStrategy[Any] = st.floats(width=32 if kind == "float" else 64)
    else:
        low, high = _INT_RANGES[kind]
        scalar = st.one_of(st.integers(low, high), st.sampled_from([low, high, 0, 1, -1 % high]))
    return st.lists(scalar, min_size=length, max_size=length) if length else scalar


@st.composite
def handled_messages(draw: st.DrawFn) -> Any:
    """A message of an id the endpoint handles, every field anywhere in its wire range."""
    cls = apm.mavlink_map[draw(st.sampled_from(HANDLED))]
    values = {}
    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        length = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        values[name] = draw(_OURS[name] if name in _OURS else _field(kind, length))
    return cls(**values)


def _still_answers(h: Harness, gcs: FakeGcs) -> None:
    gcs.clear()
    h.send(gcs, gcs.mav.param_request_read_encode(1, 1, b"MAX_DEPTH", -1))
    assert [m.param_id for m in gcs.received("PARAM_VALUE")] == ["MAX_DEPTH"]


@FUZZ
@given(st.lists(handled_messages(), min_size=1, max_size=8), st.floats(0.0, 30.0))
def test_any_field_values_of_every_handled_message(messages: list[Any], later_s: float) -> None:
    gcs = FakeGcs("udp")
    h = Harness(gcs)
    for message in messages:
        before = len(gcs.received("COMMAND_ACK"))
        h.send(gcs, message)
        if message.get_msgId() in (apm.MAVLINK_MSG_ID_COMMAND_LONG,
                                   apm.MAVLINK_MSG_ID_COMMAND_INT):
            acks = gcs.received("COMMAND_ACK")[before:]
            assert [a.command for a in acks if a.command == message.command] == [message.command]
    h.run_until(h.now + later_s)
    assert h.endpoint.fault_reports() == []  # no service raised
    _still_answers(h, gcs)


@FUZZ
@given(st.data())
def test_a_frame_corrupted_anywhere_changes_nothing(data: st.DataObject) -> None:
    gcs = FakeGcs("udp")
    h = Harness(gcs)
    message = data.draw(handled_messages())
    frame = bytearray(gcs.pack(message))
    position = data.draw(st.integers(1, len(frame) - 1))  # the marker stays: a candidate frame
    frame[position] ^= data.draw(st.integers(1, 255))
    params_before = h.vehicle.params.version()
    h.feed(gcs, bytes(frame) + bytes(300))
    stats = h.endpoint.channel_stats("udp")
    if stats.messages_in == 0:  # refused: nothing may have changed
        assert h.vehicle.calls == [] and h.vehicle.params.version() == params_before
        assert stats.crc_errors + stats.unknown_frames + stats.garbage_bytes > 0
    _still_answers(h, gcs)


def test_a_thousand_system_ids_leave_every_table_bounded_and_expiring() -> None:
    gcs = FakeGcs("udp")
    h = Harness(gcs)
    for i in range(1000):
        gcs.mav.srcSystem, gcs.mav.srcComponent = 2 + i % 250, 1 + i // 250  # never ours
        before = len(gcs.received("COMMAND_ACK"))
        h.send(gcs, gcs.mav.command_long_encode(1, 1, apm.MAV_CMD_REQUEST_MESSAGE, 0,
                                                300,  # PROTOCOL_VERSION
                                                0, 0, 0, 0, 0, 0))
        assert len(gcs.received("COMMAND_ACK")) == before + 1  # each one answered
        if i % 10 == 0:  # a hundred parameter lists asked for (each 62 PARAM_VALUE)
            h.send(gcs, gcs.mav.param_request_list_encode(1, 1))
    endpoint = h.endpoint
    assert len(endpoint._commands._last) == routing.MAX_PARTNERS
    assert len(endpoint._params._lists) <= params_service.MAX_LISTS
    h.run_until(h.now + commands.CONFIRMATION_MEMORY_S + 1.0)
    assert endpoint._commands._last == {} and endpoint._params._lists == {}
    assert endpoint.fault_reports() == []
    _still_answers(h, gcs)


def _mission_acks(gcs: FakeGcs) -> list[int]:
    return [extra_fields(m, MissionAckExt)["type"] for m in gcs.received("MISSION_ACK")]


def test_oversized_and_truncated_mission_uploads() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    for count in (MISSION_CAPACITY + 1, 65_535):
        h.send(gcs, gcs.mav.mission_count_encode(1, 1, count, 0))
    assert _mission_acks(gcs) == [MissionResult.NO_SPACE] * 2
    gcs.clear()
    h.send(gcs, gcs.mav.mission_count_encode(1, 1, 3, 0))  # then only item 0, and silence
    h.send(gcs, gcs.mav.mission_item_int_encode(1, 1, 0, 2, 112, 1, 1, 5.0, 0, 0, 0, 0, 0, 0, 0))
    h.run_until(h.now + 10.0)
    assert _mission_acks(gcs) == [MissionResult.OPERATION_CANCELLED]
    requested = [m.seq for m in gcs.received("MISSION_REQUEST_INT")]
    assert requested == [0, 1] + [1] * mission_service.MAX_RETRIES
    assert h.vehicle.mission == ()  # nothing stored from the broken upload
    frame = gcs.pack(gcs.mav.mission_item_int_encode(1, 1, 0, 2, 112, 1, 1, 5.0, 0, 0, 0, 0, 0,
                                                     0, 0))
    for cut in range(1, len(frame)):  # every truncation of a frame, then a good one
        h.feed(gcs, frame[:cut])
        h.feed(gcs, bytes(300))
    assert h.vehicle.mission == () and h.endpoint.fault_reports() == []
    _still_answers(h, gcs)


def test_oversized_and_truncated_parameter_and_file_transfers() -> None:
    gcs = FakeGcs("qgc")
    h = Harness(gcs)
    long_name = b"X" * 16  # no NUL: the longest name the wire carries
    h.send(gcs, gcs.mav.param_set_encode(1, 1, long_name, 1.0, apm.MAV_PARAM_TYPE_REAL32))
    assert gcs.received("PARAM_ERROR")[-1].error == apm.MAV_PARAM_ERROR_DOES_NOT_EXIST
    for value in (3.4e38, -3.4e38, float("inf"), float("nan")):
        h.send(gcs, gcs.mav.param_set_encode(1, 1, b"MAX_DEPTH", value,
                                             apm.MAV_PARAM_TYPE_REAL32))
    assert h.vehicle.params.value("MAX_DEPTH") == 10.0
    for payload in ([255] * 251, [0] * 251, [3, 0] + [0] * 249):
        h.send(gcs, gcs.mav.file_transfer_protocol_encode(0, 1, 1, payload))
    assert h.endpoint.fault_reports() == []
    _still_answers(h, gcs)


def test_a_datagram_cut_short_does_not_hold_back_the_next_one() -> None:
    """Found by `make fuzz`: a datagram ending in a frame header (fd 3e 3e: "62 bytes
    follow") left the parser waiting, and the next datagram's PARAM_REQUEST_READ was taken
    into that candidate frame and not answered until more bytes came."""
    gcs = FakeGcs("udp")
    h = Harness()
    h.gcs = {"udp": gcs}
    h.endpoint.add_channel("udp", datagram=True)
    h.feed(gcs, b"\xfd\x3e\x3e")
    _still_answers(h, gcs)
    assert h.endpoint.channel_stats("udp").garbage_bytes == 3
    stream = FakeGcs("tcp")
    h.gcs["tcp"] = stream
    h.endpoint.add_channel("tcp")  # a byte stream: the frame may continue
    h.feed(stream, gcs.pack(gcs.mav.heartbeat_encode(6, 8, 0, 0, 0))[:5])
    assert h.endpoint.channel_stats("tcp").garbage_bytes == 0
