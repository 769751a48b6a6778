"""The runner's headless ground station: MAVLink 2 over UDP, as any ground station talks.

The runner adds `--gcs udpout:127.0.0.1:PORT` to the daemon's command line, PORT being the
local port `GcsClient.open()` bound; the daemon sends there and the client answers to whatever
address the vehicle's datagrams came from, like QGroundControl on 14550. Nothing here reaches
into the daemon: arming, modes, setpoints and missions go over the wire and are acknowledged
(or refused) the way a real ground station would see.

pymavlink's ardupilotmega dialect is used as a codec (`MavlinkCodec`), never `mavutil`.
Waits (`command`, `upload_mission`) are bounded by wall-clock time-outs; progress events
(heartbeat seen, mission items reached) are asyncio events the runner awaits.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.protocol.mavlink_codec import MavlinkCodec
from gcs_scripts.link import enum_name
from gcs_scripts.mission_files import Item

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
VEHICLE_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
MISSION_TYPE = mavlink.MAV_MISSION_TYPE_MISSION
_DEPTH_ONLY_MASK = 0xFFF & ~mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
_ATTITUDE_ONLY_MASK = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                       | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)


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


class GcsClient(asyncio.DatagramProtocol):
    """One ground station on a local UDP port, talking to one vehicle.

    Args:
        vehicle_system_id: the vehicle's MAVLink system id.
        on_text: called with (severity, text) for every STATUSTEXT from the vehicle.
    """

    def __init__(self, vehicle_system_id: int,
                 on_text: Callable[[int, str], None] = lambda severity, text: None) -> None:
        self._codec = MavlinkCodec(mavlink, system_id=GCS_SYSTEM_ID, component_id=GCS_COMPONENT_ID)
        self._vehicle_id = vehicle_system_id
        self._on_text = on_text
        self._transport: asyncio.DatagramTransport | None = None
        self._peer: tuple[str, int] | None = None
        self._acks: dict[int, asyncio.Future[int]] = {}
        self._mission: _Upload | None = None
        self.heartbeat_seen = asyncio.Event()
        self.heartbeat_received = asyncio.Event()
        self.heartbeat: VehicleHeartbeat | None = None
        self.items_reached: list[int] = []
        self.mission_total: int | None = None
        self.mission_done = asyncio.Event()

    async def open(self, host: str = "127.0.0.1") -> int:
        """Bind a free UDP port on host and return it (the daemon's `udpout` target)."""
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(lambda: self, local_addr=(host, 0))
        port: int = transport.get_extra_info("sockname")[1]
        return port

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = cast(asyncio.DatagramTransport, transport)

    def close(self) -> None:
        """Close the socket."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        result = self._codec.parse(data)
        for message in result.messages:
            if (message.get_srcSystem(), message.get_srcComponent()) != (
                    self._vehicle_id, VEHICLE_COMPONENT_ID):
                continue
            self._peer = (str(addr[0]), int(addr[1]))
            handler = _HANDLERS.get(message.get_type())
            if handler is not None:
                handler(self, message)

    # ------------------------------------------------------------------ sending

    def _send(self, message: Any) -> None:
        if self._transport is None or self._peer is None:
            return
        self._transport.sendto(self._codec.pack(message), self._peer)

    def send_heartbeat(self) -> None:
        """One GCS HEARTBEAT (the runner sends one per second of vehicle time)."""
        self._send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))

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
        padded = [float(p) for p in params] + [0.0] * (7 - len(params))
        future: asyncio.Future[int] = asyncio.get_running_loop().create_future()
        self._acks[command] = future
        self._send(mavlink.MAVLink_command_long_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, command, 0, *padded))
        try:
            return await asyncio.wait_for(future, timeout_s)
        except TimeoutError:
            raise GcsTimeout(f"no COMMAND_ACK for {enum_name('MAV_CMD', command)} within "
                             f"{timeout_s:g} s") from None
        finally:
            self._acks.pop(command, None)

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
        upload = _Upload(tuple(items))
        self._mission = upload
        self.items_reached.clear()
        self.mission_done.clear()
        self.mission_total = None
        self._send(mavlink.MAVLink_mission_count_message(
            self._vehicle_id, VEHICLE_COMPONENT_ID, len(items), MISSION_TYPE))
        try:
            while upload.result is None:
                upload.changed.clear()
                try:
                    await asyncio.wait_for(upload.changed.wait(), timeout_s)
                except TimeoutError:
                    raise GcsTimeout(f"mission upload stalled after item {upload.last_sent} "
                                     f"of {len(items)} ({timeout_s:g} s without an answer)"
                                     ) from None
        finally:
            self._mission = None
        if upload.result == mavlink.MAV_MISSION_ACCEPTED:
            self.mission_total = len(items)
        return upload.result

    # ------------------------------------------------------------------ receiving

    def _on_heartbeat(self, message: Any) -> None:
        armed = bool(message.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.heartbeat = VehicleHeartbeat(message.custom_mode, armed, message.system_status)
        self.heartbeat_seen.set()
        self.heartbeat_received.set()

    def _on_command_ack(self, message: Any) -> None:
        future = self._acks.get(message.command)
        if future is not None and not future.done():
            future.set_result(int(message.result))

    def _on_mission_request(self, message: Any) -> None:
        upload = self._mission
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
        upload.changed.set()

    def _on_mission_ack(self, message: Any) -> None:
        upload = self._mission
        if upload is not None and message.mission_type == MISSION_TYPE and upload.result is None:
            upload.result = int(message.type)
            upload.changed.set()

    def _on_item_reached(self, message: Any) -> None:
        self.items_reached.append(int(message.seq))
        if self.mission_total is not None and message.seq >= self.mission_total - 1:
            self.mission_done.set()

    def _on_mission_current(self, message: Any) -> None:
        total = getattr(message, "total", 0)
        if total:
            self.mission_total = int(total)
        past_end = self.mission_total is not None and message.seq >= self.mission_total
        if past_end or getattr(message, "mission_state", 0) == mavlink.MISSION_STATE_COMPLETE:
            self.mission_done.set()

    def _on_statustext(self, message: Any) -> None:
        text = message.text
        if isinstance(text, bytes):
            text = text.decode("utf-8", "replace")
        self._on_text(int(message.severity), str(text).rstrip("\x00"))


@dataclass
class _Upload:
    """One mission upload in progress: the items, the vehicle's final answer once it came,
    an event set by every answer, and the last item sent."""

    items: tuple[Item, ...]
    result: int | None = None
    changed: asyncio.Event = field(default_factory=asyncio.Event)
    last_sent: int = -1


_HANDLERS: dict[str, Callable[[GcsClient, Any], None]] = {
    "HEARTBEAT": GcsClient._on_heartbeat,
    "COMMAND_ACK": GcsClient._on_command_ack,
    "MISSION_REQUEST_INT": GcsClient._on_mission_request,
    "MISSION_REQUEST": GcsClient._on_mission_request,
    "MISSION_ACK": GcsClient._on_mission_ack,
    "MISSION_ITEM_REACHED": GcsClient._on_item_reached,
    "MISSION_CURRENT": GcsClient._on_mission_current,
    "STATUSTEXT": GcsClient._on_statustext,
}
