"""The MCU emulator's firmware watchdog and command checks, on simulated time."""

from __future__ import annotations

import pytest

from autopilot.errors import LocalLinkError
from autopilot.link_contract import CommandFlags, McuStatus, PistonCommand
from autopilot.protocol.dialect import reefglider_mcu
from autopilot.protocol.mavlink_codec import MavlinkCodec
from autopilot.protocol.mcu_link import (
    AUTOPILOT_COMPONENT_ID,
    McuLink,
    SensorFrameReceived,
    command_to_message,
)
from sitl.mcu_emulator import McuEmulator
from tests.helpers import TICK_S, LinkPair, make_frame

SURFACE = (100.0, 100.0, 100.0, 100.0)
COMMANDED = (40.0, 45.0, 55.0, 60.0)


def frame_status(events: list[object]) -> McuStatus:
    (event,) = [e for e in events if isinstance(e, SensorFrameReceived)]
    return event.frame.status


def test_watchdog_surfaces_500_ms_after_commands_stop_and_recovers() -> None:
    pair = LinkPair(timeout_s=1.0)
    assert pair.mcu.effective_targets(0.0) == (SURFACE, CommandFlags.NONE, True)  # boot
    for tick in range(10):
        pair.tick(tick, now=tick * TICK_S)
    # the command for tick 9 arrived at 0.18 s
    assert pair.mcu.effective_targets(0.19) == (COMMANDED, CommandFlags.ARMED, False)
    # The daemon falls silent: frames keep coming, commands do not.
    surfacing_ticks = []
    for tick in range(10, 40):
        now = tick * TICK_S
        targets, flags, active = pair.mcu.effective_targets(now)
        if active:
            assert (targets, flags) == (SURFACE, CommandFlags.NONE)
        else:
            assert (targets, flags) == (COMMANDED, CommandFlags.ARMED)
        events = pair.tick(tick, now=now, answer=False)
        if frame_status(events) & McuStatus.WATCHDOG_SURFACING:
            surfacing_ticks.append(tick)
    # 0.18 s + 0.5 s = 0.68 s = tick 34: the first frame to report it, and every one after.
    assert surfacing_ticks == list(range(34, 40))
    assert pair.mcu.stats.timeouts == 1
    # Commands return: the next valid one ends the surfacing at once.
    events = pair.tick(40, now=40 * TICK_S)
    assert frame_status(events) == McuStatus.WATCHDOG_SURFACING  # sent before the command
    assert pair.mcu.effective_targets(40 * TICK_S) == (COMMANDED, CommandFlags.ARMED, False)
    events = pair.tick(41, now=41 * TICK_S)
    assert frame_status(events) == McuStatus.NONE
    assert pair.mcu.stats.frames_lost == 40 - 9 - 1  # ticks 10..39 went unanswered


def test_watchdog_trips_exactly_at_500_ms() -> None:
    mcu = McuEmulator()
    link = McuLink()
    mcu.send_sensor_frame(make_frame(0))
    link.receive_data(mcu.data_to_send(), 1.0)
    link.send_command(PistonCommand(0, COMMANDED, CommandFlags.ARMED))
    mcu.receive_data(link.data_to_send(), 1.0)
    assert mcu.effective_targets(1.4999)[2] is False
    assert mcu.effective_targets(1.5) == (SURFACE, CommandFlags.NONE, True)


def test_hold_flag_is_passed_through() -> None:
    pair = LinkPair()
    pair.tick(0, now=0.0)
    pair.mcu.send_sensor_frame(make_frame(1))
    pair.link.receive_data(pair.mcu.data_to_send(), 0.02)
    pair.link.send_command(PistonCommand(1, COMMANDED, CommandFlags.ARMED | CommandFlags.HOLD))
    pair.mcu.receive_data(pair.link.data_to_send(), 0.02)
    assert pair.mcu.effective_targets(0.03) == (
        COMMANDED,
        CommandFlags.ARMED | CommandFlags.HOLD,
        False,
    )


def forged(
    tick: int, *, component: int = AUTOPILOT_COMPONENT_ID, target_system: int = 1
) -> bytes:
    codec = MavlinkCodec(reefglider_mcu, system_id=1, component_id=component)
    return codec.pack(
        command_to_message(PistonCommand(tick, COMMANDED, CommandFlags.ARMED), target_system)
    )


@pytest.mark.parametrize(
    "data",
    [
        forged(5),  # answers a tick the MCU has not sent yet
        forged(2, component=190),  # not from the autopilot
        forged(2, target_system=9),  # addressed to another vehicle
        forged(1),  # not newer than the command in force (tick 1)
    ],
    ids=["future-tick", "wrong-sender", "wrong-target", "stale"],
)
def test_commands_that_break_the_rules_are_rejected(data: bytes) -> None:
    mcu = McuEmulator()
    for tick in range(3):
        mcu.send_sensor_frame(make_frame(tick))
    mcu.receive_data(forged(1), 0.0)
    assert mcu.stats.frames_received == 1
    mcu.receive_data(data, 0.01)
    assert mcu.stats.frames_rejected == 1
    last = mcu.last_command()
    assert last is not None and last.tick == 1


def test_out_of_range_targets_are_rejected_by_the_mcu() -> None:
    mcu = McuEmulator()
    mcu.send_sensor_frame(make_frame(0))
    message = reefglider_mcu.MAVLink_reefglider_mcu_command_message(1, 158, 0, [0, 0, 0, 101], 1)
    codec = MavlinkCodec(reefglider_mcu, system_id=1, component_id=AUTOPILOT_COMPONENT_ID)
    mcu.receive_data(codec.pack(message), 0.0)
    assert mcu.stats.frames_rejected == 1
    assert mcu.last_command() is None
    assert mcu.effective_targets(0.0)[2] is True


def test_emulator_misuse_is_local() -> None:
    mcu = McuEmulator()
    mcu.effective_targets(1.0)
    with pytest.raises(LocalLinkError):
        mcu.receive_data(b"", 0.5)
    with pytest.raises(LocalLinkError):
        mcu.send_sensor_frame(make_frame(-1))
    assert mcu.data_to_send() == b""
    with pytest.raises(LocalLinkError):
        McuEmulator(system_id=256)
