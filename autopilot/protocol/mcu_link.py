"""The daemon's end of the MCU serial link, sans-IO (docs/mcu-link.md).

Theory of operation. The MCU sends one REEFGLIDER_MCU_SENSORS frame per 20 ms tick (and a
HEARTBEAT once a second); the daemon answers each with one REEFGLIDER_MCU_COMMAND carrying the
same tick. `McuLink` turns received bytes into `SensorFrameReceived` events plus link-health
events (CRC errors, garbage bytes, tick gaps, loss and return of the link) and turns
`PistonCommand`s into bytes to send. It reads no clock: every call that needs time takes `now`
(monotonic seconds), and `next_deadline()` tells the shell when to call `handle_timer()`.

The link's state follows `_TRANSITIONS`: WAITING until the first sensor frame, then UP; UP goes
LOST after `timeout_s` without a sensor frame (one `LinkLost`), LOST goes UP on the next frame
(one `LinkRestored`). An unexpected internal exception leaves the link in ERROR, where every
further call raises `LocalLinkError` (h11's rule): remote garbage is counted and dropped, never
raised.

The conversions between the state.py contracts and the dialect's messages live here too, so that
the MCU emulator in sitl/ speaks exactly the same encoding.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from autopilot.errors import LocalLinkError
from autopilot.link_contract import (
    PISTON_NAMES,
    CommandFlags,
    ImuCalibration,
    McuStatus,
    PistonCommand,
    SensorFrame,
)
from autopilot.protocol.dialect import reefglider_mcu as dialect
from autopilot.protocol.mavlink_codec import MavlinkCodec, MavlinkMessage, ParseResult

AUTOPILOT_COMPONENT_ID = dialect.MAV_COMP_ID_AUTOPILOT1  # 1: the daemon, as ground stations know it
MCU_COMPONENT_ID = dialect.MAV_COMP_ID_PERIPHERAL  # 158: never mistaken for an autopilot
SENSORS_MSG_ID = dialect.MAVLINK_MSG_ID_REEFGLIDER_MCU_SENSORS  # 59000
COMMAND_MSG_ID = dialect.MAVLINK_MSG_ID_REEFGLIDER_MCU_COMMAND  # 59001
TICK_PERIOD_S = 0.02
STROKE_MM = 100.0
_UINT32_MAX = 2**32 - 1
_UINT64_MAX = 2**64 - 1
_UINT16_MAX = 2**16 - 1


@dataclass(frozen=True, slots=True)
class LinkStats:
    """Counters of one end of the MCU link since it was created.

    Attributes:
        frames_received: valid frames of the kind this end expects (sensor frames at the daemon,
            accepted command frames at the MCU).
        frames_sent: frames of the kind this end sends (commands at the daemon, sensor frames
            at the MCU; heartbeats are not counted).
        crc_errors: candidate frames that failed the integrity check: bad checksum or flags, or
            a message id the dialect lacks, whose checksum cannot be checked.
        garbage_bytes: bytes received that belong to no valid frame.
        sequence_gaps: breaks in the peer's MAVLink sequence number.
        frames_lost: ticks missing between consecutive frames (the peer's or the line's loss).
        timeouts: times the peer fell silent (LinkLost at the daemon, watchdog trips at the MCU).
        other_messages: valid frames that are not the expected kind (HEARTBEAT, foreign ids).
        frames_rejected: valid expected frames refused by content (the MCU's command checks).
    """

    frames_received: int = 0
    frames_sent: int = 0
    crc_errors: int = 0
    garbage_bytes: int = 0
    sequence_gaps: int = 0
    frames_lost: int = 0
    timeouts: int = 0
    other_messages: int = 0
    frames_rejected: int = 0

    @property
    def commands_sent(self) -> int:
        """The daemon's name for `frames_sent`: command frames sent."""
        return self.frames_sent


class LinkCounters:
    """The mutable tally behind `LinkStats`, shared by both ends of the link."""

    def __init__(self) -> None:
        self.frames_received = 0
        self.frames_sent = 0
        self.crc_errors = 0
        self.garbage_bytes = 0
        self.sequence_gaps = 0
        self.frames_lost = 0
        self.timeouts = 0
        self.other_messages = 0
        self.frames_rejected = 0

    def add_parse(self, result: ParseResult) -> None:
        """Add what one codec parse found."""
        self.crc_errors += result.crc_errors + result.unknown_frames
        self.garbage_bytes += result.garbage_bytes
        self.sequence_gaps += result.sequence_gaps

    def snapshot(self) -> LinkStats:
        """The counters as a frozen value."""
        return LinkStats(
            frames_received=self.frames_received,
            frames_sent=self.frames_sent,
            crc_errors=self.crc_errors,
            garbage_bytes=self.garbage_bytes,
            sequence_gaps=self.sequence_gaps,
            frames_lost=self.frames_lost,
            timeouts=self.timeouts,
            other_messages=self.other_messages,
            frames_rejected=self.frames_rejected,
        )


class MonotonicNow:
    """Checks that the `now` arguments of a link never go backwards (local misuse)."""

    def __init__(self) -> None:
        self._last: float | None = None

    def check(self, now: float) -> None:
        """Raise LocalLinkError if now is not finite or earlier than the previous now (s)."""
        if not math.isfinite(now):
            raise LocalLinkError(f"now must be finite, got {now}")
        if self._last is not None and now < self._last:
            raise LocalLinkError(f"now went backwards: {now} s after {self._last} s")
        self._last = now


# ---- conversions between the state.py contracts and the dialect's messages ----------------


def _check_int(name: str, value: int, high: int) -> None:
    if not 0 <= value <= high:
        raise LocalLinkError(f"{name} must be 0..{high}, got {value}")


def sensor_frame_to_message(frame: SensorFrame) -> MavlinkMessage:
    """Build the REEFGLIDER_MCU_SENSORS message carrying frame, field for field.

    Floats go on the wire as float32 (pressure keeps better than 0.03 Pa near 3 bar).

    Raises:
        LocalLinkError: an integer field does not fit its wire type.
    """
    _check_int("tick", frame.tick, _UINT32_MAX)
    _check_int("mcu_time_us", frame.mcu_time_us, _UINT64_MAX)
    _check_int("status", int(frame.status), _UINT16_MAX)
    calib = frame.imu_calib
    for name in ("system", "gyro", "accel", "mag"):
        _check_int(f"imu_calib.{name}", getattr(calib, name), 3)
    p_rad_s, q_rad_s, r_rad_s = frame.rate_body_rad_s
    message: MavlinkMessage = dialect.MAVLink_reefglider_mcu_sensors_message(
        tick=frame.tick,
        time_boot_us=frame.mcu_time_us,
        q=list(frame.quat_wxyz),
        rollspeed=p_rad_s,
        pitchspeed=q_rad_s,
        yawspeed=r_rad_s,
        calib_sys=calib.system,
        calib_gyro=calib.gyro,
        calib_accel=calib.accel,
        calib_mag=calib.mag,
        pressure=frame.pressure_pa,
        temperature=frame.temperature_c,
        piston=list(frame.piston_mm),
        voltage_battery=frame.battery_v,
        leak=int(frame.leak),
        status=int(frame.status),
    )
    return message


def sensor_frame_from_message(
    message: dialect.MAVLink_reefglider_mcu_sensors_message,
) -> SensorFrame:
    """Decode a REEFGLIDER_MCU_SENSORS message into the SensorFrame it carries."""
    w, x, y, z = (float(v) for v in message.q)
    fl, bl, br, fr = (float(v) for v in message.piston)
    return SensorFrame(
        tick=int(message.tick),
        mcu_time_us=int(message.time_boot_us),
        quat_wxyz=(w, x, y, z),
        rate_body_rad_s=(
            float(message.rollspeed),
            float(message.pitchspeed),
            float(message.yawspeed),
        ),
        imu_calib=ImuCalibration(
            system=int(message.calib_sys),
            gyro=int(message.calib_gyro),
            accel=int(message.calib_accel),
            mag=int(message.calib_mag),
        ),
        pressure_pa=float(message.pressure),
        temperature_c=float(message.temperature),
        piston_mm=(fl, bl, br, fr),
        battery_v=float(message.voltage_battery),
        leak=bool(message.leak),
        status=McuStatus(int(message.status)),
    )


def command_problem(command: PistonCommand) -> str | None:
    """Why command may not be sent or applied, or None when it is valid.

    Valid: tick fits uint32, every target finite and within 0..100 mm, only known flag bits.
    """
    if not 0 <= command.tick <= _UINT32_MAX:
        return f"tick must be 0..{_UINT32_MAX}, got {command.tick}"
    for name, target_mm in zip(PISTON_NAMES, command.target_mm, strict=True):
        if not (math.isfinite(target_mm) and 0.0 <= target_mm <= STROKE_MM):
            return f"target {name} must be within 0..{STROKE_MM:g} mm, got {target_mm}"
    known = CommandFlags.ARMED | CommandFlags.HOLD
    if int(command.flags) & ~int(known):
        return f"unknown command flag bits 0x{int(command.flags) & ~int(known):x}"
    return None


def command_to_message(command: PistonCommand, mcu_system_id: int) -> MavlinkMessage:
    """Build the REEFGLIDER_MCU_COMMAND message for command, addressed to the MCU.

    Raises:
        LocalLinkError: the command is not valid (see `command_problem`).
    """
    problem = command_problem(command)
    if problem is not None:
        raise LocalLinkError(f"refusing to send command: {problem}")
    message: MavlinkMessage = dialect.MAVLink_reefglider_mcu_command_message(
        target_system=mcu_system_id,
        target_component=MCU_COMPONENT_ID,
        tick=command.tick,
        target=list(command.target_mm),
        flags=int(command.flags),
    )
    return message


def command_from_message(message: dialect.MAVLink_reefglider_mcu_command_message) -> PistonCommand:
    """Decode a REEFGLIDER_MCU_COMMAND message (flags may hold unknown bits: check them)."""
    fl, bl, br, fr = (float(v) for v in message.target)
    return PistonCommand(
        tick=int(message.tick), target_mm=(fl, bl, br, fr), flags=CommandFlags(int(message.flags))
    )


# ---- events ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SensorFrameReceived:
    """A valid sensor frame arrived at `now` (monotonic s)."""

    frame: SensorFrame
    now: float


@dataclass(frozen=True, slots=True)
class CrcError:
    """`count` candidate frames failed the integrity check in one receive_data call."""

    count: int


@dataclass(frozen=True, slots=True)
class GarbageBytes:
    """`count` bytes that belong to no valid frame were dropped in one receive_data call."""

    count: int


@dataclass(frozen=True, slots=True)
class TickGap:
    """A sensor frame's tick was not the one expected: got > expected means got - expected
    ticks were lost; got < expected means the MCU restarted (or repeated itself)."""

    expected: int
    got: int


@dataclass(frozen=True, slots=True)
class LinkLost:
    """No sensor frame for timeout_s; raised by handle_timer at `now` (monotonic s)."""

    now: float


@dataclass(frozen=True, slots=True)
class LinkRestored:
    """The first sensor frame after a LinkLost arrived at `now` (monotonic s)."""

    now: float


McuEvent = SensorFrameReceived | CrcError | GarbageBytes | TickGap | LinkLost | LinkRestored


# ---- the link state machine -----------------------------------------------------------------


class LinkState(enum.Enum):
    """Where the daemon's end of the link stands."""

    WAITING = enum.auto()  # no sensor frame yet
    UP = enum.auto()  # sensor frames arriving
    LOST = enum.auto()  # silent for timeout_s
    ERROR = enum.auto()  # an internal error happened; the object is unusable


class _Input(enum.Enum):
    SENSOR_FRAME = enum.auto()
    SILENCE = enum.auto()


_TRANSITIONS: dict[tuple[LinkState, _Input], LinkState] = {
    (LinkState.WAITING, _Input.SENSOR_FRAME): LinkState.UP,
    (LinkState.UP, _Input.SENSOR_FRAME): LinkState.UP,
    (LinkState.UP, _Input.SILENCE): LinkState.LOST,
    (LinkState.LOST, _Input.SENSOR_FRAME): LinkState.UP,
}


class McuLink:
    """The daemon's end of the MCU link: bytes and `now` in, events and bytes out.

    Args:
        timeout_s: silence after the last sensor frame before LinkLost, in s.
        system_id: MAVLink system id of the vehicle (shared by daemon and MCU), 1..255.

    Raises:
        LocalLinkError: timeout_s is not positive or system_id is out of range.
    """

    def __init__(self, *, timeout_s: float = 0.1, system_id: int = 1) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise LocalLinkError(f"timeout_s must be positive, got {timeout_s}")
        self._codec = MavlinkCodec(
            dialect, system_id=system_id, component_id=AUTOPILOT_COMPONENT_ID
        )
        self._system_id = system_id
        self._timeout_s = timeout_s
        self._state = LinkState.WAITING
        self._clock = MonotonicNow()
        self._counters = LinkCounters()
        self._events: list[McuEvent] = []
        self._outbox: list[bytes] = []
        self._last_tick: int | None = None
        self._last_frame_at: float | None = None

    @property
    def state(self) -> LinkState:
        """The link's current state."""
        return self._state

    @property
    def stats(self) -> LinkStats:
        """The counters since creation, as a frozen value."""
        return self._counters.snapshot()

    def receive_data(self, data: bytes, now: float) -> None:
        """Feed bytes read from the serial port at `now` (monotonic s). Never raises on garbage.

        Raises:
            LocalLinkError: now is not finite or went backwards, or the link is in ERROR.
        """
        with self._guard():
            self._clock.check(now)
            result = self._codec.parse(data)
            self._counters.add_parse(result)
            for message in result.messages:
                self._handle_message(message, now)
            crc_errors = result.crc_errors + result.unknown_frames
            if crc_errors:
                self._events.append(CrcError(crc_errors))
            if result.garbage_bytes:
                self._events.append(GarbageBytes(result.garbage_bytes))

    def events_received(self) -> list[McuEvent]:
        """Events since the previous call, oldest first (drained)."""
        events, self._events = self._events, []
        return events

    def send_command(self, command: PistonCommand) -> None:
        """Queue one command frame for the MCU.

        Raises:
            LocalLinkError: the command is not valid (see `command_problem`), or the link is in
                ERROR. Nothing is queued then.
        """
        with self._guard():
            self._outbox.append(self._codec.pack(command_to_message(command, self._system_id)))
            self._counters.frames_sent += 1

    def data_to_send(self) -> bytes:
        """Bytes to write to the serial port since the previous call (drained)."""
        data = b"".join(self._outbox)
        self._outbox.clear()
        return data

    def next_deadline(self) -> float | None:
        """When the link times out if no sensor frame arrives (monotonic s), or None."""
        if self._state is LinkState.UP and self._last_frame_at is not None:
            return self._last_frame_at + self._timeout_s
        return None

    def handle_timer(self, now: float) -> None:
        """Let the link notice silence at `now` (monotonic s); early or repeated calls are fine.

        Raises:
            LocalLinkError: now is not finite or went backwards, or the link is in ERROR.
        """
        with self._guard():
            self._clock.check(now)
            deadline = self.next_deadline()
            if deadline is not None and now >= deadline:
                self._step(_Input.SILENCE)
                self._counters.timeouts += 1
                self._events.append(LinkLost(now))

    @contextmanager
    def _guard(self) -> Iterator[None]:
        """Refuse calls in ERROR; enter ERROR on any unexpected exception (h11's rule)."""
        if self._state is LinkState.ERROR:
            raise LocalLinkError("the MCU link is in ERROR after an earlier internal error")
        try:
            yield
        except LocalLinkError:
            raise
        except Exception:
            self._state = LinkState.ERROR
            raise

    def _step(self, event: _Input) -> LinkState:
        """Apply one input to the state table; return the previous state."""
        previous = self._state
        try:
            self._state = _TRANSITIONS[(previous, event)]
        except KeyError:
            raise RuntimeError(f"no transition from {previous.name} on {event.name}") from None
        return previous

    def _handle_message(self, message: MavlinkMessage, now: float) -> None:
        if not (
            message.get_msgId() == SENSORS_MSG_ID
            and message.get_srcSystem() == self._system_id
            and message.get_srcComponent() == MCU_COMPONENT_ID
        ):
            self._counters.other_messages += 1
            return
        assert isinstance(message, dialect.MAVLink_reefglider_mcu_sensors_message)
        frame = sensor_frame_from_message(message)
        if self._last_tick is not None and frame.tick != self._last_tick + 1:
            expected = self._last_tick + 1
            self._events.append(TickGap(expected=expected, got=frame.tick))
            self._counters.frames_lost += max(0, frame.tick - expected)
        self._last_tick = frame.tick
        self._last_frame_at = now
        self._counters.frames_received += 1
        if self._step(_Input.SENSOR_FRAME) is LinkState.LOST:
            self._events.append(LinkRestored(now))
        self._events.append(SensorFrameReceived(frame=frame, now=now))
