"""Test helpers: the two ends of the MCU link joined by a fake wire, and a real pty.

`LinkPair` joins the daemon's `McuLink` to the sitl `McuEmulator` (h11's ConnectionPair). The
wire between them (`Wire`) carries one tick's bytes at a time and can drop them, corrupt a byte,
or splice garbage in front; receivers are fed in one chunk or byte by byte (`feed`).
`RawPty` is a real pseudo-terminal in raw mode for the tests that go through the OS.
"""

from __future__ import annotations

import os
import select
import tty
from dataclasses import dataclass, field, replace
from types import TracebackType

from autopilot.link_contract import (
    CommandFlags,
    ImuCalibration,
    McuStatus,
    PistonCommand,
    SensorFrame,
)
from autopilot.protocol.mcu_link import McuEvent, McuLink, SensorFrameReceived
from sitl.mcu_emulator import McuEmulator

MAGIC_BYTES = frozenset((0xFD, 0xFE))  # MAVLink 2 and MAVLink 1 start markers
TICK_S = 0.02


def make_frame(tick: int, *, status: McuStatus = McuStatus.NONE) -> SensorFrame:
    """A sensor frame whose values depend on tick and are exact in float32 (so a decoded
    frame equals the sent one exactly, watchdog bit aside)."""
    nan = float("nan")
    return SensorFrame(
        tick=tick,
        mcu_time_us=20_000 * tick + 7,
        quat_wxyz=(0.5, -0.5, 0.5, -0.5),
        rate_body_rad_s=(tick / 1024.0, -tick / 2048.0, 0.125),
        imu_calib=ImuCalibration(system=3, gyro=3, accel=2, mag=tick % 4),
        pressure_pa=101_325.0 + 0.5 * tick,
        temperature_c=20.0 + tick / 64.0,
        piston_mm=(50.0, 25.5, nan, 75.25),
        battery_v=12.0 + (tick % 8) / 16.0,
        leak=tick % 7 == 0,
        status=status,
    )


def comparable(frame: SensorFrame) -> SensorFrame:
    """frame with its piston readings as strings, so NaN compares equal to NaN."""
    return replace(frame, piston_mm=tuple(repr(x) for x in frame.piston_mm))  # type: ignore[arg-type]


def flip(byte: int) -> int:
    """A different byte value that is not a MAVLink start marker."""
    for mask in (0x55, 0x0F, 0xF0, 0x01):
        if (byte ^ mask) not in MAGIC_BYTES:
            return byte ^ mask
    raise AssertionError("unreachable")


def feed(receiver: McuLink | McuEmulator, data: bytes, now: float, *, bytewise: bool) -> None:
    """Hand data to receiver in one chunk, or one byte per receive_data call."""
    if bytewise:
        for index in range(len(data)):
            receiver.receive_data(data[index : index + 1], now)
    else:
        receiver.receive_data(data, now)


@dataclass
class WireLog:
    """What the wire did, so tests can work out the counters they expect."""

    sent: list[bytes] = field(default_factory=list)
    delivered: list[bytes] = field(default_factory=list)
    dropped: int = 0
    corrupted: int = 0
    garbage_bytes: int = 0


class Wire:
    """One direction of the fake serial line: carries one transmission at a time."""

    def __init__(self) -> None:
        self.log = WireLog()

    def carry(
        self,
        data: bytes,
        *,
        drop: bool = False,
        corrupt_index: int | None = None,
        garbage: bytes = b"",
    ) -> bytes:
        """Return what arrives at the far end for data sent by the near end.

        Args:
            data: the bytes the sender wrote.
            drop: lose them all.
            corrupt_index: flip the byte at this index (negative counts from the end).
            garbage: bytes spliced in front of them.
        """
        self.log.sent.append(data)
        if drop:
            self.log.dropped += 1
            return b""
        out = bytearray(data)
        if corrupt_index is not None:
            out[corrupt_index] = flip(out[corrupt_index])
            self.log.corrupted += 1
        self.log.garbage_bytes += len(garbage)
        arrived = bytes(garbage) + bytes(out)
        self.log.delivered.append(arrived)
        return arrived


class LinkPair:
    """The daemon's McuLink and the sitl McuEmulator joined by two fake wires."""

    def __init__(self, *, timeout_s: float = 0.1, system_id: int = 1) -> None:
        self.link = McuLink(timeout_s=timeout_s, system_id=system_id)
        self.mcu = McuEmulator(system_id=system_id)
        self.up = Wire()  # MCU -> daemon
        self.down = Wire()  # daemon -> MCU

    def mcu_sends(self, tick: int) -> bytes:
        """The MCU's bytes for one tick (a HEARTBEAT first on every 50th tick)."""
        self.mcu.send_sensor_frame(make_frame(tick))
        return self.mcu.data_to_send()

    def daemon_answers(
        self,
        events: list[McuEvent],
        targets_mm: tuple[float, float, float, float] = (40.0, 45.0, 55.0, 60.0),
        flags: CommandFlags = CommandFlags.ARMED,
    ) -> bytes:
        """The daemon's command bytes answering every sensor frame among events."""
        for event in events:
            if isinstance(event, SensorFrameReceived):
                self.link.send_command(PistonCommand(event.frame.tick, targets_mm, flags))
        return self.link.data_to_send()

    def tick(
        self, tick: int, now: float, *, answer: bool = True, bytewise: bool = False
    ) -> list[McuEvent]:
        """One lockstep tick over clean wires: MCU frame up, command down (if answer).

        Returns:
            The daemon's events for this tick.
        """
        feed(self.link, self.up.carry(self.mcu_sends(tick)), now, bytewise=bytewise)
        events = self.link.events_received()
        commands = self.daemon_answers(events)
        if answer:
            feed(self.mcu, self.down.carry(commands), now, bytewise=bytewise)
        return events


class RawPty:
    """A real pseudo-terminal in raw mode: `mcu_fd` is the master, `host_fd` the slave (the
    end the daemon opens as it would /dev/ttyACM0). Use as a context manager."""

    def __init__(self) -> None:
        self.mcu_fd, self.host_fd = os.openpty()
        tty.setraw(self.host_fd)

    def __enter__(self) -> RawPty:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        os.close(self.mcu_fd)
        os.close(self.host_fd)

    def transfer(self, write_fd: int, read_fd: int, data: bytes, timeout_s: float = 5.0) -> bytes:
        """Write data to write_fd and return exactly the bytes that come out of read_fd.

        Writes in pieces while draining the other end, so a stream larger than the pty's
        buffer never blocks. Waits on select for data, never sleeps.
        """
        received = bytearray()
        sent = 0
        while len(received) < len(data):
            want_write = [write_fd] if sent < len(data) else []
            readable, writable, _ = select.select([read_fd], want_write, [], timeout_s)
            if not readable and not writable:
                raise TimeoutError(f"pty moved {len(received)} of {len(data)} bytes")
            if writable:
                sent += os.write(write_fd, data[sent : sent + 512])
            if readable:
                received += os.read(read_fd, 4096)
        return bytes(received)

    def mcu_to_host(self, data: bytes) -> bytes:
        """Bytes the MCU writes, as the daemon reads them."""
        return self.transfer(self.mcu_fd, self.host_fd, data)

    def host_to_mcu(self, data: bytes) -> bytes:
        """Bytes the daemon writes, as the MCU reads them."""
        return self.transfer(self.host_fd, self.mcu_fd, data)
