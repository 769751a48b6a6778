"""The MCU link's daemon end and codec: encoding, the state table, timers, counters, misuse."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega, common

from autopilot.errors import LocalLinkError
from autopilot.link_contract import CommandFlags, McuStatus, PistonCommand
from autopilot.protocol.dialect import reefglider_mcu
from autopilot.protocol.mavlink_codec import MavlinkCodec
from autopilot.protocol.mcu_link import (
    _TRANSITIONS,
    AUTOPILOT_COMPONENT_ID,
    COMMAND_MSG_ID,
    MCU_COMPONENT_ID,
    SENSORS_MSG_ID,
    CrcError,
    GarbageBytes,
    LinkLost,
    LinkRestored,
    LinkState,
    McuLink,
    SensorFrameReceived,
    TickGap,
    _Input,
    sensor_frame_to_message,
)
from sitl.mcu_emulator import McuEmulator
from tests.helpers import LinkPair, comparable, flip, make_frame

ROOT = Path(__file__).resolve().parents[2]


def mcu_bytes(ticks: range) -> list[bytes]:
    """One MCU transmission per tick, from a fresh emulator."""
    mcu = McuEmulator()
    out = []
    for tick in ticks:
        mcu.send_sensor_frame(make_frame(tick))
        out.append(mcu.data_to_send())
    return out


def test_ids_are_free_in_common_and_ardupilotmega() -> None:
    for msg_id in (SENSORS_MSG_ID, COMMAND_MSG_ID):
        assert msg_id not in common.mavlink_map
        assert msg_id not in ardupilotmega.mavlink_map
    assert (SENSORS_MSG_ID, COMMAND_MSG_ID) == (59000, 59001)
    assert MCU_COMPONENT_ID == 158 != AUTOPILOT_COMPONENT_ID == 1


def test_sensor_frame_survives_the_wire_field_for_field() -> None:
    link = McuLink()
    frame = make_frame(123)
    codec = MavlinkCodec(reefglider_mcu, system_id=1, component_id=MCU_COMPONENT_ID)
    wire = codec.pack(sensor_frame_to_message(frame))
    assert wire[0] == 0xFD  # MAVLink 2
    assert int.from_bytes(wire[7:10], "little") == 59000
    link.receive_data(wire, now=2.5)
    (event,) = link.events_received()
    assert isinstance(event, SensorFrameReceived)
    assert event.now == 2.5
    assert comparable(event.frame) == comparable(frame)
    assert math.isnan(event.frame.piston_mm[2])


def test_floats_are_carried_as_float32() -> None:
    link = McuLink()
    frame = make_frame(1)
    odd = type(frame)(**{**{n: getattr(frame, n) for n in frame.__slots__}, "pressure_pa": 0.1})
    codec = MavlinkCodec(reefglider_mcu, system_id=1, component_id=MCU_COMPONENT_ID)
    link.receive_data(codec.pack(sensor_frame_to_message(odd)), now=0.0)
    (event,) = link.events_received()
    assert isinstance(event, SensorFrameReceived)
    assert event.frame.pressure_pa == float(np.float32(0.1))
    np.testing.assert_allclose(event.frame.pressure_pa, 0.1, rtol=1e-7)


def test_command_is_addressed_to_the_mcu() -> None:
    link = McuLink(system_id=7)
    link.send_command(PistonCommand(42, (0.0, 12.5, 99.5, 100.0), CommandFlags.ARMED))
    data = link.data_to_send()
    assert link.data_to_send() == b""
    mav = reefglider_mcu.MAVLink(None)
    (msg,) = mav.parse_buffer(data)
    assert msg.get_msgId() == COMMAND_MSG_ID
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (7, 1)
    assert (msg.target_system, msg.target_component) == (7, 158)
    assert msg.tick == 42
    assert list(msg.target) == [0.0, 12.5, 99.5, 100.0]
    assert msg.flags == 1
    assert link.stats.commands_sent == 1


@pytest.mark.parametrize(
    "command",
    [
        PistonCommand(1, (50.0, 50.0, 50.0, 100.5), CommandFlags.NONE),
        PistonCommand(1, (-0.1, 50.0, 50.0, 50.0), CommandFlags.NONE),
        PistonCommand(1, (50.0, math.nan, 50.0, 50.0), CommandFlags.NONE),
        PistonCommand(-1, (50.0, 50.0, 50.0, 50.0), CommandFlags.NONE),
        PistonCommand(2**32, (50.0, 50.0, 50.0, 50.0), CommandFlags.NONE),
        PistonCommand(1, (50.0, 50.0, 50.0, 50.0), CommandFlags(8)),
    ],
)
def test_invalid_commands_are_local_misuse_and_queue_nothing(command: PistonCommand) -> None:
    link = McuLink()
    with pytest.raises(LocalLinkError):
        link.send_command(command)
    assert link.data_to_send() == b""
    assert link.stats.commands_sent == 0
    assert link.state is LinkState.WAITING  # misuse does not break the link


def test_constructor_and_clock_misuse() -> None:
    with pytest.raises(LocalLinkError):
        McuLink(timeout_s=0.0)
    with pytest.raises(LocalLinkError):
        McuLink(system_id=0)
    link = McuLink()
    link.receive_data(b"", now=1.0)
    with pytest.raises(LocalLinkError):
        link.receive_data(b"", now=0.5)
    with pytest.raises(LocalLinkError):
        link.handle_timer(math.nan)


def test_codec_refuses_mavlink1_dialect_modules() -> None:
    from pymavlink.dialects.v10 import common as common_v1

    with pytest.raises(LocalLinkError, match="MAVLink 2"):
        MavlinkCodec(common_v1, system_id=1, component_id=1)


@pytest.mark.parametrize("state,link_input", list(itertools.product(LinkState, _Input)))
def test_every_state_input_pair_is_in_the_table_or_impossible(
    state: LinkState, link_input: _Input
) -> None:
    """The table lists exactly the transitions the link can take; the rest cannot occur:
    SILENCE needs a deadline, which only UP has, and ERROR refuses every call."""
    possible = state is not LinkState.ERROR and (
        link_input is _Input.SENSOR_FRAME or state is LinkState.UP
    )
    assert ((state, link_input) in _TRANSITIONS) == possible


def test_timeout_loses_and_a_frame_restores_the_link() -> None:
    link = McuLink(timeout_s=0.1)
    frames = mcu_bytes(range(3))
    assert link.next_deadline() is None
    link.receive_data(frames[0], now=10.0)
    assert link.state is LinkState.UP
    assert link.next_deadline() == pytest.approx(10.1)
    link.events_received()
    link.handle_timer(10.09)
    assert link.events_received() == []
    link.handle_timer(10.1)
    assert link.events_received() == [LinkLost(10.1)]
    assert link.state is LinkState.LOST
    assert link.next_deadline() is None
    link.handle_timer(11.0)  # already lost: nothing more
    assert link.events_received() == []
    link.receive_data(frames[1], now=11.5)
    events = link.events_received()
    assert events[0] == LinkRestored(11.5)
    assert isinstance(events[1], SensorFrameReceived)
    assert link.stats.timeouts == 1
    assert link.next_deadline() == pytest.approx(11.6)


def test_tick_gaps_and_mcu_restart() -> None:
    link = McuLink()
    sent = mcu_bytes(range(10))
    for tick in (0, 1, 4, 5, 9):
        link.receive_data(sent[tick], now=tick * 0.02)
    gaps = [e for e in link.events_received() if isinstance(e, TickGap)]
    assert gaps == [TickGap(expected=2, got=4), TickGap(expected=6, got=9)]
    restarted = mcu_bytes(range(1))[0]  # a rebooted MCU starts at tick 0
    link.receive_data(restarted, now=1.0)
    assert [e for e in link.events_received() if isinstance(e, TickGap)] == [TickGap(10, 0)]
    stats = link.stats
    assert stats.frames_received == 6
    assert stats.frames_lost == 2 + 3
    assert stats.sequence_gaps == 2 + 1  # two gaps, and the new MCU's sequence restarted


def test_corrupted_length_byte_does_not_swallow_the_next_frames() -> None:
    """pymavlink alone drops a whole candidate on a bad checksum; the codec resynchronises."""
    link = McuLink()
    sent = mcu_bytes(range(1, 6))
    bad = bytearray(sent[0])
    bad[1] = 255  # claims a 255-byte payload: would cover the next frames
    link.receive_data(bytes(bad) + b"".join(sent[1:]) + bytes(300), now=0.0)
    ticks = [e.frame.tick for e in link.events_received() if isinstance(e, SensorFrameReceived)]
    assert ticks == [2, 3, 4, 5]
    stats = link.stats
    assert stats.crc_errors >= 1
    assert stats.frames_lost == 0  # tick 1 was the first seen


def test_error_and_garbage_events_report_counts() -> None:
    link = McuLink()
    frame = bytearray(mcu_bytes(range(1, 2))[0])
    frame[-1] = flip(frame[-1])
    assert not (set(frame[1:]) & {0xFD, 0xFE})  # the rescan of its tail finds no new start
    link.receive_data(b"\x00\x01\x02" + bytes(frame), now=0.0)
    assert link.events_received() == [CrcError(1), GarbageBytes(3 + len(frame))]


def test_heartbeat_and_foreign_messages_are_counted_not_decoded() -> None:
    link = McuLink()
    link.receive_data(b"".join(mcu_bytes(range(0, 2))), now=0.0)  # tick 0 carries a HEARTBEAT
    gcs = MavlinkCodec(reefglider_mcu, system_id=255, component_id=190)
    link.receive_data(gcs.pack(sensor_frame_to_message(make_frame(2))), now=0.01)
    stats = link.stats
    assert stats.frames_received == 2
    assert stats.other_messages == 2  # the MCU's HEARTBEAT, and a sensor frame from system 255


def test_watchdog_bit_reaches_the_daemon() -> None:
    pair = LinkPair()
    events = pair.tick(0, now=0.0)
    (frame_event,) = [e for e in events if isinstance(e, SensorFrameReceived)]
    assert frame_event.frame.status == McuStatus.WATCHDOG_SURFACING  # boot: no command yet
    pair.mcu.effective_targets(0.01)
    events = pair.tick(1, now=0.02)
    (frame_event,) = [e for e in events if isinstance(e, SensorFrameReceived)]
    assert frame_event.frame.status == McuStatus.NONE


def test_committed_dialect_module_matches_the_xml() -> None:
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_mcu_dialect.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_an_internal_error_leaves_the_link_in_error(monkeypatch: pytest.MonkeyPatch) -> None:
    link = McuLink()

    def broken(data: bytes) -> None:
        raise RuntimeError("bug")

    monkeypatch.setattr(link._codec, "parse", broken)
    with pytest.raises(RuntimeError):
        link.receive_data(b"\x00", now=0.0)
    assert link.state is LinkState.ERROR
    with pytest.raises(LocalLinkError, match="ERROR"):
        link.receive_data(b"", now=0.1)
    with pytest.raises(LocalLinkError, match="ERROR"):
        link.send_command(PistonCommand(0, (50.0, 50.0, 50.0, 50.0), CommandFlags.NONE))
