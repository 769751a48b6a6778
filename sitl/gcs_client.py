"""The runner's headless ground station: MAVLink 2 as any ground station talks it.

`GroundStation` is the protocol, sans-IO: bytes from the vehicle go to `receive`, frames to
the vehicle leave through `_transmit`, and what it has learnt (the vehicle's HEARTBEAT, COMMAND_ACK
results, parameter echoes and refusals, the mission upload's progress, the items reached) is plain
state. Two shells drive it:

- `GcsClient` (here): a UDP socket in the event loop. The runner adds
  `--gcs udpout:127.0.0.1:PORT` to the daemon's command line, PORT being the local port
  `GcsClient.open()` bound; the daemon sends there and the client answers to whatever address
  the vehicle's datagrams came from, like QGroundControl on 14550. Waits (`command`,
  `upload_mission`, `synchronise`) are bounded by wall-clock time-outs. `drain()` reads every
  datagram already received, so that the lockstep can see, before it advances the plant, what
  the daemon sent while it answered a frame.
- `sitl.inprocess.InProcessGcs`: the same protocol fed straight into the daemon's `GcsEndpoint`
  in one process.

Nothing here reaches into the daemon: parameters, arming, modes, setpoints and missions go over
the wire and are acknowledged (or refused) the way a real ground station would see. pymavlink's
ardupilotmega dialect is used as a codec (`MavlinkCodec`), never `mavutil`.
"""

from __future__ import annotations

import asyncio
import functools
import math
import socket
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.protocol.mavlink_codec import MavlinkCodec
from gcs_scripts.link import enum_name
from gcs_scripts.mission_files import Item

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
VEHICLE_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
MISSION_TYPE = mavlink.MAV_MISSION_TYPE_MISSION
UINT16_MAX = 0xFFFF  # MISSION_CURRENT.total with no mission (common.xml)
_DEPTH_ONLY_MASK = 0xFFF & ~mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
_ATTITUDE_ONLY_MASK = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)
_DATAGRAM_MAX = 65536


class GcsTimeout(TimeoutError):
    """The vehicle did not answer in time; the message says what was awaited."""


@dataclass(frozen=True, slots=True)
class VehicleHeartbeat:
    """The latest HEARTBEAT of the vehicle.

    Attributes:
        custom_mode: the mode number (ArduSub's numbering).
        armed: the MAV_MODE_FLAG_SAFETY_ARMED bit.
        system_status: MAV_STATE.
    """

    custom_mode: int
    armed: bool
    system_status: int


@dataclass(frozen=True, slots=True)
class ParamAnswer:
    """The vehicle's answer to a PARAM_SET.

    Attributes:
        value: the value it echoed (the stored one), or None (a refusal answered first).
        error: the PARAM_ERROR's MAV_PARAM_ERROR code when it refused, else None.
    """

    value: float | None
    error: int | None


@dataclass
class MissionUpload:
    """One mission upload in progress.

    Attributes:
        items: the mission, seq 0 first.
        result: the vehicle's final MAV_MISSION_RESULT once it came, else None.
        last_sent: the last item sent (-1 before the first).
        answers: messages of the vehicle in this upload so far (requests and the ACK).
    """

    items: tuple[Item, ...]
    result: int | None = None
    last_sent: int = -1
    answers: int = 0


class GroundStation:
    """The headless ground station's side of MAVLink, without I/O.

    Args:
        vehicle_system_id: the vehicle's MAVLink system id.
        on_text: called with (severity, text) for every STATUSTEXT from the vehicle.
    """

    def __init__(self, vehicle_system_id: int,
                 on_text: Callable[[int, str], None] = lambda severity, text: None) -> None:
        self._codec = MavlinkCodec(mavlink, system_id=GCS_SYSTEM_ID, component_id=GCS_COMPONENT_ID)
        self._vehicle_id = vehicle_system_id
        self._on_text = on_text
        self.heartbeat: VehicleHeartbeat | None = None
        self.acks: dict[int, int] = {}
        self.upload: MissionUpload | None = None
        self.items_reached: list[int] = []
        self.mission_total: int | None = None
        self.mission_complete = False
        self._states_reported = False  # MISSION_CURRENT.mission_state seen
        self.timesync_answers: set[int] = set()
        self.param_values: dict[str, float] = {}
        self.param_errors: dict[str, int] = {}

    # ------------------------------------------------------------------ the shell's part

    def _transmit(self, frame: bytes) -> None:
        """Send one frame to the vehicle (the shell's job)."""
        raise NotImplementedError

    def _changed(self) -> None:
        """Called after every message of the vehicle was handled (the shell may wake waiters)."""

    # ------------------------------------------------------------------ receiving

    def receive(self, data: bytes) -> None:
        """Bytes from the vehicle (one datagram, or any slice of a stream)."""
        result = self._codec.parse(data)
        for message in result.messages:
            if (message.get_srcSystem(), message.get_srcComponent()) != (
                    self._vehicle_id, VEHICLE_COMPONENT_ID):
                continue
            handler = _HANDLERS.get(message.get_type())
            if handler is not None:
                handler(self, message)
            self._changed()

    # ------------------------------------------------------------------ sending

    def _send(self, message: Any) -> None:
        self._transmit(self._codec.pack(message))

    def send_heartbeat(self) -> None:
        """One GCS HEARTBEAT (the runner sends one per second of vehicle time)."""
        self._send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))

    def send_timesync(self, token: int) -> None:
        """A TIMESYNC request (tc1 = 0) whose answer echoes `token` in ts1: everything sent
        before it has been handled once the answer is in `timesync_answers`."""
        self.timesync_answers.discard(token)
        self._send(mavlink.MAVLink_timesync_message(0, token))

    def send_depth_target(self, depth_m: float) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT with only z used: alt = -depth (m), relative frame."""
        self._send(mavlink.MAVLink_set_position_target_global_int_message(
            0, self._vehicle_id, VEHICLE_COMPONENT_ID, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            _DEPTH_ONLY_MASK, 0, 0, -depth_m, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

    def send_attitude_target(self, roll_deg: float, pitch_deg: float) -> None:
        """SET_ATTITUDE_TARGET with the attitude only (yaw 0; the vehicle ignores it)."""
        roll, pitch = math.radians(roll_deg) / 2.0, math.radians(pitch_deg) / 2.0
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        q = [cr * cp, sr * cp, cr * sp, -sr * sp]
        self._send(mavlink.MAVLink_set_attitude_target_message(
            0, self._vehicle_id, VEHICLE_COMPONENT_ID, _ATTITUDE_ONLY_MASK, q, 0.0, 0.0, 0.0, 0.0))

    def send_command(self, command: int, params: Sequence[float]) -> None:
        """COMMAND_LONG (up to seven parameters, the rest 0); its result lands in `acks`."""
        padded = [float(p) for p in params] + [0.0] * (7 - len(params))
        self.acks.pop(command, None)
        self._send(mavlink.MAVLink_command_long_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, command, 0, *padded))

    def send_param_set(self, name: str, value: float) -> None:
        """PARAM_SET (REAL32, as the vehicle takes every parameter); the echoed value lands in
        `param_values`, a PARAM_ERROR's code in `param_errors` (before the echo of the old
        value)."""
        self.param_values.pop(name, None)
        self.param_errors.pop(name, None)
        self._send(mavlink.MAVLink_param_set_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, name.encode("ascii"), value,
            mavlink.MAV_PARAM_TYPE_REAL32))

    def param_answer(self, name: str) -> ParamAnswer | None:
        """The vehicle's answer to the last PARAM_SET of `name` (its PARAM_ERROR, or the echo
        of the stored value), or None until one came."""
        if name not in self.param_values and name not in self.param_errors:
            return None
        return ParamAnswer(self.param_values.get(name), self.param_errors.get(name))

    def start_upload(self, items: Sequence[Item]) -> MissionUpload:
        """MISSION_COUNT for `items`; the vehicle's requests are answered as they come."""
        upload = MissionUpload(tuple(items))
        self.upload = upload
        self.items_reached.clear()
        self.mission_complete = False
        self.mission_total = None
        self._send(mavlink.MAVLink_mission_count_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, len(upload.items), MISSION_TYPE))
        return upload

    def finish_upload(self, upload: MissionUpload) -> None:
        """The upload is over (answered or abandoned): the mission counts from now on."""
        self.upload = None
        if upload.result == mavlink.MAV_MISSION_ACCEPTED:
            self.mission_total = len(upload.items)

    # ------------------------------------------------------------------ handlers

    def _on_heartbeat(self, message: Any) -> None:
        armed = bool(message.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.heartbeat = VehicleHeartbeat(message.custom_mode, armed, message.system_status)

    def _on_command_ack(self, message: Any) -> None:
        self.acks[int(message.command)] = int(message.result)

    def _on_timesync(self, message: Any) -> None:
        if message.tc1 != 0:
            self.timesync_answers.add(int(message.ts1))

    def _on_param_value(self, message: Any) -> None:
        self.param_values[_param_name(message.param_id)] = float(message.param_value)

    def _on_param_error(self, message: Any) -> None:
        self.param_errors[_param_name(message.param_id)] = int(message.error)

    def _on_mission_request(self, message: Any) -> None:
        upload = self.upload
        if upload is None or message.mission_type != MISSION_TYPE:
            return
        if not 0 <= message.seq < len(upload.items):
            return
        item = upload.items[message.seq]
        self._send(mavlink.MAVLink_mission_item_int_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, message.seq, item.frame, item.command,
            item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4,
            item.x, item.y, item.z, MISSION_TYPE))
        upload.last_sent = message.seq
        upload.answers += 1

    def _on_mission_ack(self, message: Any) -> None:
        upload = self.upload
        if upload is not None and message.mission_type == MISSION_TYPE and upload.result is None:
            upload.result = int(message.type)
            upload.answers += 1

    def _on_item_reached(self, message: Any) -> None:
        self.items_reached.append(int(message.seq))
        # Reaching the last item ends the mission only for a vehicle that does not say so
        # itself: a last DO_JUMP is "reached" and the mission goes on from its target.
        if not self._states_reported and self.mission_total is not None \
                and message.seq >= self.mission_total - 1:
            self.mission_complete = True

    def _on_mission_current(self, message: Any) -> None:
        total = getattr(message, "total", 0)
        if total and total != UINT16_MAX:  # UINT16_MAX: no mission
            self.mission_total = int(total)
        state = getattr(message, "mission_state", 0)
        if state:  # MAVLink 2's MISSION_CURRENT extension: the vehicle says where it is
            self._states_reported = True
            if state == mavlink.MISSION_STATE_COMPLETE:
                self.mission_complete = True
        elif self.mission_total is not None and message.seq >= self.mission_total:
            self.mission_complete = True

    def _on_statustext(self, message: Any) -> None:
        text = message.text
        if isinstance(text, bytes):
            text = text.decode("utf-8", "replace")
        self._on_text(int(message.severity), str(text).rstrip("\x00"))


class GcsClient(GroundStation):
    """One ground station on a local UDP port, talking to one vehicle.

    Args:
        vehicle_system_id: the vehicle's MAVLink system id.
        on_text: called with (severity, text) for every STATUSTEXT from the vehicle.
    """

    def __init__(self, vehicle_system_id: int,
                 on_text: Callable[[int, str], None] = lambda severity, text: None) -> None:
        super().__init__(vehicle_system_id, on_text)
        self._socket: socket.socket | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._peer: tuple[str, int] | None = None
        self._progress = asyncio.Event()
        self._timesync_token = 0
        self.heartbeat_seen = asyncio.Event()
        self.mission_done = asyncio.Event()

    async def open(self, host: str = "127.0.0.1") -> int:
        """Bind a free UDP port on host and return it (the daemon's `udpout` target)."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        sock.bind((host, 0))
        self._socket = sock
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(sock.fileno(), self.drain)
        port: int = sock.getsockname()[1]
        return port

    def close(self) -> None:
        """Close the socket."""
        if self._socket is not None:
            if self._loop is not None:
                self._loop.remove_reader(self._socket.fileno())
            self._socket.close()
            self._socket = None

    def drain(self) -> None:
        """Handle every datagram received so far (the loop calls it when the socket is readable;
        the lockstep calls it before each tick)."""
        sock = self._socket
        while sock is not None:
            try:
                data, addr = sock.recvfrom(_DATAGRAM_MAX)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP port unreachable from an earlier send, on some systems
                continue
            self._peer = (str(addr[0]), int(addr[1]))
            self.receive(data)

    def _transmit(self, frame: bytes) -> None:
        if self._socket is None or self._peer is None:
            return
        try:
            self._socket.sendto(frame, self._peer)
        except OSError:
            pass  # a full socket buffer or an unreachable peer: lost, as UDP is

    def _changed(self) -> None:
        if self.heartbeat is not None:
            self.heartbeat_seen.set()
        if self.mission_complete:
            self.mission_done.set()
        self._progress.set()

    async def _until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Wait until condition holds, re-checked after each message (False after timeout_s
        of wall-clock time)."""
        try:
            async with asyncio.timeout(timeout_s):
                while not condition():
                    self._progress.clear()
                    await self._progress.wait()
        except TimeoutError:
            return condition()
        return True

    async def command(self, command: int, params: Sequence[float], timeout_s: float) -> int:
        """COMMAND_LONG, then wait for its COMMAND_ACK.

        Args:
            command: the MAV_CMD id.
            params: up to seven parameters (the rest are 0).
            timeout_s: wall-clock time to wait for the ACK (s).

        Returns:
            The ACK's MAV_RESULT.

        Raises:
            GcsTimeout: no ACK in time.
        """
        self.send_command(command, params)
        if not await self._until(lambda: command in self.acks, timeout_s):
            raise GcsTimeout(f"no COMMAND_ACK for {enum_name('MAV_CMD', command)} within "
                             f"{timeout_s:g} s")
        return self.acks.pop(command)

    async def set_param(self, name: str, value: float, timeout_s: float) -> ParamAnswer:
        """PARAM_SET, then wait for the echoed PARAM_VALUE (or a PARAM_ERROR).

        Raises:
            GcsTimeout: no echo within timeout_s (wall clock).
        """
        self.send_param_set(name, value)
        if not await self._until(lambda: self.param_answer(name) is not None, timeout_s):
            raise GcsTimeout(f"no PARAM_VALUE for {name} within {timeout_s:g} s")
        answer = self.param_answer(name)
        assert answer is not None, "waited for"
        return answer

    async def upload_mission(self, items: Sequence[Item], timeout_s: float) -> int:
        """The mission upload protocol: MISSION_COUNT, an item per request, the final ACK.

        Answers MISSION_REQUEST_INT and the older MISSION_REQUEST alike with MISSION_ITEM_INT.

        Args:
            items: the mission, seq 0 first.
            timeout_s: wall-clock time allowed between two messages of the vehicle (s).

        Returns:
            The final MISSION_ACK's MAV_MISSION_RESULT.

        Raises:
            GcsTimeout: the vehicle stopped answering.
        """
        self.mission_done.clear()
        upload = self.start_upload(items)
        try:
            while upload.result is None:
                answered = functools.partial(_answered_since, upload, upload.answers)
                if not await self._until(answered, timeout_s):
                    raise GcsTimeout(f"mission upload stalled after item {upload.last_sent} "
                                     f"of {len(upload.items)} ({timeout_s:g} s without an "
                                     "answer)")
        finally:
            self.finish_upload(upload)
        return upload.result

    async def synchronise(self, timeout_s: float) -> bool:
        """Send a TIMESYNC and wait for its answer: everything sent before it has then been
        handled by the vehicle. Returns False after timeout_s (wall clock) without it."""
        self._timesync_token += 1
        token = self._timesync_token
        self.send_timesync(token)
        return await self._until(lambda: token in self.timesync_answers, timeout_s)


def _param_name(raw: str | bytes) -> str:
    """param_id as text (up to 16 characters, NUL-terminated only when shorter)."""
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else raw
    return text.split("\0", 1)[0]


def _answered_since(upload: MissionUpload, answers: int) -> bool:
    return upload.answers != answers


_HANDLERS: dict[str, Callable[[GroundStation, Any], None]] = {
    "HEARTBEAT": GroundStation._on_heartbeat,
    "COMMAND_ACK": GroundStation._on_command_ack,
    "TIMESYNC": GroundStation._on_timesync,
    "PARAM_VALUE": GroundStation._on_param_value,
    "PARAM_ERROR": GroundStation._on_param_error,
    "MISSION_REQUEST_INT": GroundStation._on_mission_request,
    "MISSION_REQUEST": GroundStation._on_mission_request,
    "MISSION_ACK": GroundStation._on_mission_ack,
    "MISSION_ITEM_REACHED": GroundStation._on_item_reached,
    "MISSION_CURRENT": GroundStation._on_mission_current,
    "STATUSTEXT": GroundStation._on_statustext,
}
