"""The ground-station end of a MAVLink link, for the blocking operator tools.

pymavlink's `mavutil` is fine here (STYLE.md): these tools run on the operator's laptop and wait
for one answer at a time. Every wait is bounded: `Link` never blocks past the deadline it is
given, and it keeps sending a GCS HEARTBEAT once a second so that a daemon reached through
`udpout:` or `tcp:` learns where to send, and its GCS-loss failsafe stays quiet.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

# MAVLink 2 before mavutil is imported (reference section 8): without it pymavlink loads the
# v1.0 dialect and cannot send extension fields such as mission_type.
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

mavlink = mavutil.mavlink

__all__ = ["GcsError", "Link", "Message", "VehicleId", "enum_name", "mavlink", "mavutil"]

DEFAULT_URL = "udpin:0.0.0.0:14550"
DEFAULT_SOURCE_SYSTEM = 255
SOURCE_COMPONENT = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190, as QGroundControl uses
DEFAULT_TIMEOUT_S = 5.0
GCS_HEARTBEAT_PERIOD_S = 1.0
COMMAND_RESEND_S = 1.5

Message = Any  # a pymavlink MAVLink_message; pymavlink has no type hints


def _radio_only(mav: Any, msg_id: int) -> bool:
    return msg_id in (mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO)


class GcsError(Exception):
    """An operator-tool failure; the message is the one-line reason the tool prints."""


@dataclass(frozen=True, slots=True)
class VehicleId:
    """The vehicle a link talks to, from its first HEARTBEAT."""

    system: int
    component: int
    mav_type: int
    autopilot: int


def enum_name(enum: str, value: int) -> str:
    """The dialect's name for an enum value, e.g. MAV_RESULT_DENIED, or ENUM(<value>)."""
    entry = mavlink.enums.get(enum, {}).get(value)
    return str(entry.name) if entry is not None else f"{enum}({value})"


class Link:
    """A MAVLink connection to one vehicle, with bounded waits.

    Args:
        url: a mavutil connection string (udpin:, udpout:, tcp:, a serial device).
        source_system: this tool's system id (255, like QGroundControl and MAVProxy).
        timeout_s: how long to wait for the vehicle and for each answer, s.
        signing_key: MAVLink 2 signing key (32 bytes) for a vehicle that signs, or None.

    Raises:
        GcsError: the connection cannot be opened.
    """

    def __init__(self, url: str, source_system: int, timeout_s: float,
                 signing_key: bytes | None = None) -> None:
        if timeout_s <= 0:
            raise GcsError(f"--timeout must be > 0, not {timeout_s:g}")
        self.timeout_s = timeout_s
        self.statustexts: list[tuple[int, str]] = []
        try:
            self._conn = mavutil.mavlink_connection(
                url,
                source_system=source_system,
                source_component=SOURCE_COMPONENT,
                dialect="ardupilotmega",
                autoreconnect=False,
                retries=0,  # a refused tcp: connection fails at once, not after 3 s of retries
            )
        except Exception as exc:  # mavutil raises bare socket and serial errors
            raise GcsError(f"cannot open {url}: {exc}") from exc
        self.url = url
        self.mav = self._conn.mav
        self.sign_with(signing_key)
        self._next_heartbeat = 0.0
        self._vehicle: VehicleId | None = None
        self.last_heartbeat: Message | None = None

    def sign_with(self, key: bytes | None) -> None:
        """Sign what this link sends with `key` and refuse unsigned frames but RADIO_STATUS and
        RADIO (pymavlink's MAVLink 2 signing, the timestamp from the clock); None: neither."""
        if key is None:
            self._conn.disable_signing()
        else:
            self._conn.setup_signing(key, sign_outgoing=True, link_id=0,
                                     allow_unsigned_callback=_radio_only)

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def vehicle(self) -> VehicleId:
        """The vehicle, once `wait_vehicle` has found it."""
        if self._vehicle is None:
            raise GcsError("no vehicle yet (wait_vehicle first)")
        return self._vehicle

    def deadline(self) -> float:
        """Monotonic time, s, by which the next answer must have come."""
        return time.monotonic() + self.timeout_s

    def _keepalive(self) -> None:
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink.MAV_STATE_ACTIVE)
            self._next_heartbeat = now + GCS_HEARTBEAT_PERIOD_S

    def receive(
        self,
        types: Sequence[str] | None,
        until: float,
        accept: Callable[[Message], bool] = lambda _msg: True,
        resend: Callable[[], None] | None = None,
        resend_every_s: float = COMMAND_RESEND_S,
    ) -> Message | None:
        """The next message of one of `types` that `accept` takes, or None at `until`.

        Args:
            types: MAVLink message names to wait for; None for any message from the vehicle.
            until: monotonic deadline, s.
            accept: further test on a message of the right type.
            resend: called every `resend_every_s` while waiting (a request that may be lost).
            resend_every_s: resend period, s.
        """
        wanted = None if types is None else list(set(types) | {"HEARTBEAT", "STATUSTEXT"})
        next_resend = time.monotonic() + resend_every_s
        while True:
            self._keepalive()
            now = time.monotonic()
            if now >= until:
                return None
            if resend is not None and now >= next_resend:
                resend()
                next_resend = now + resend_every_s
            wait_s = min(until, next_resend if resend else until, self._next_heartbeat) - now
            msg = self._conn.recv_match(type=wanted, blocking=True, timeout=max(wait_s, 0.01))
            if msg is None:
                continue
            if not self._from_vehicle(msg):
                continue
            kind = msg.get_type()
            if kind == "HEARTBEAT":
                self.last_heartbeat = msg
            elif kind == "STATUSTEXT":
                self.statustexts.append((int(msg.severity), str(msg.text)))
            if (types is None or kind in types) and accept(msg):
                return msg

    def _from_vehicle(self, msg: Message) -> bool:
        if msg.get_type() == "BAD_DATA":
            return False
        if self._vehicle is None:
            return True
        return bool(msg.get_srcSystem() == self._vehicle.system)

    def wait_vehicle(self) -> VehicleId:
        """Wait for a HEARTBEAT from a vehicle (not a ground station) and remember it.

        Raises:
            GcsError: no vehicle heartbeat within the time-out.
        """
        def is_vehicle(msg: Message) -> bool:
            return bool(msg.type != mavlink.MAV_TYPE_GCS
                        and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID)

        msg = self.receive(["HEARTBEAT"], self.deadline(), is_vehicle)
        if msg is None:
            raise GcsError(f"no vehicle heartbeat on {self.url} within {self.timeout_s:g} s")
        self.last_heartbeat = msg
        self._vehicle = VehicleId(msg.get_srcSystem(), msg.get_srcComponent(), msg.type,
                                  msg.autopilot)
        # On udpin: the heartbeats before the vehicle's first frame went nowhere (no peer yet);
        # announce this ground station now, or a tool done within a second is never heard and
        # cannot clear a GCS failsafe.
        self._next_heartbeat = 0.0
        self._keepalive()
        return self._vehicle

    def command_long(self, command: int, params: Sequence[float]) -> Message:
        """Send COMMAND_LONG and wait for its COMMAND_ACK (resent with confirmation + 1).

        Returns:
            The final COMMAND_ACK (IN_PROGRESS answers are waited through).

        Raises:
            GcsError: no final ACK within the time-out.
        """
        vehicle = self.vehicle
        p = list(params) + [0.0] * (7 - len(params))
        confirmation = 0

        def send() -> None:
            nonlocal confirmation
            self.mav.command_long_send(vehicle.system, vehicle.component, command, confirmation,
                                       *p)
            confirmation = min(confirmation + 1, 255)

        return self._acknowledged(command, send)

    def command_int(self, command: int, frame: int, params: Sequence[float], x: int, y: int,
                    z: float) -> Message:
        """Send COMMAND_INT (params 1..4, x, y, z in `frame`) and wait for its COMMAND_ACK
        (resent unchanged: COMMAND_INT has no confirmation field).

        Raises:
            GcsError: no final ACK within the time-out.
        """
        vehicle = self.vehicle
        p = list(params) + [0.0] * (4 - len(params))

        def send() -> None:
            self.mav.command_int_send(vehicle.system, vehicle.component, frame, command, 0, 0,
                                      *p, x, y, z)

        return self._acknowledged(command, send)

    def _acknowledged(self, command: int, send: Callable[[], None]) -> Message:
        """Send, then wait for the final COMMAND_ACK of `command` (IN_PROGRESS answers waited
        through), sending again while none comes."""
        def is_ours(msg: Message) -> bool:
            return bool(msg.command == command
                        and msg.result != mavlink.MAV_RESULT_IN_PROGRESS)

        send()
        ack = self.receive(["COMMAND_ACK"], self.deadline(), is_ours, resend=send)
        if ack is None:
            raise GcsError(
                f"no COMMAND_ACK for {enum_name('MAV_CMD', command)} within {self.timeout_s:g} s"
            )
        return ack

    def new_statustexts(self, since: int) -> list[str]:
        """STATUSTEXT lines received after the first `since` of them."""
        return [text for _severity, text in self.statustexts[since:]]
