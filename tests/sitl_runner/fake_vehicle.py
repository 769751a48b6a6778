"""A fake vehicle's ground-station side over UDP: answers like the daemon, records what it got."""

from __future__ import annotations

import asyncio
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.protocol.mavlink_codec import MavlinkCodec
from sitl.headless import Gate

VEHICLE_ID = 1


class FakeVehicle(asyncio.DatagramProtocol):
    """Answers like the daemon would, and records what it was sent, in order."""

    def __init__(self, refuse_arm: int = 0, mode_result: int = mavlink.MAV_RESULT_ACCEPTED
                 ) -> None:
        self.codec = MavlinkCodec(mavlink, system_id=VEHICLE_ID, component_id=1)
        self.transport: asyncio.DatagramTransport | None = None
        self.log: list[str] = []
        self.items: list[Any] = []
        self.count = 0
        self.refuse_arm = refuse_arm
        self.mode_result = mode_result
        self.gate_closed_while_handling: list[tuple[str, bool]] = []
        self.gate: Gate | None = None
        self.peer: tuple[str, int] | None = None
        self.mission_started = asyncio.Event()
        self.params: dict[str, float] = {"CTRL_TYPE": 1.0, "HOLD_DBAND": 0.01}

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def send_heartbeat(self, custom_mode: int, addr: tuple[str, int]) -> None:
        """A submarine's HEARTBEAT in custom_mode (ArduSub's numbers), armed."""
        self.send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            custom_mode, mavlink.MAV_STATE_ACTIVE, 3), addr)

    def send(self, message: Any, addr: tuple[str, int]) -> None:
        assert self.transport is not None
        self.transport.sendto(self.codec.pack(message), addr)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        for message in self.codec.parse(data).messages:
            self.handle(message, addr)

    def handle(self, message: Any, addr: tuple[str, int]) -> None:
        self.peer = addr
        kind = message.get_type()
        if kind == "HEARTBEAT":
            return
        if self.gate is not None:
            self.gate_closed_while_handling.append((kind, self.gate.closed))
        if kind == "MISSION_COUNT":
            self.log.append(f"MISSION_COUNT {message.count}")
            self.count = message.count
            self.send(mavlink.MAVLink_mission_request_int_message(255, 190, 0), addr)
        elif kind == "MISSION_ITEM_INT":
            self.items.append(message)
            if message.seq + 1 < self.count:
                self.send(mavlink.MAVLink_mission_request_int_message(255, 190, message.seq + 1),
                          addr)
            else:
                self.log.append("MISSION_ACK")
                self.send(mavlink.MAVLink_mission_ack_message(255, 190, 0), addr)
        elif kind == "COMMAND_LONG":
            name = mavlink.enums["MAV_CMD"][message.command].name
            self.log.append(f"{name} {message.param1:g} {message.param2:g}")
            result = mavlink.MAV_RESULT_ACCEPTED
            if message.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM and self.refuse_arm:
                self.refuse_arm -= 1
                result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
                self.send(mavlink.MAVLink_statustext_message(4, b"PreArm: IMU calibration"), addr)
            if message.command == mavlink.MAV_CMD_DO_SET_MODE:
                result = self.mode_result
            self.send(mavlink.MAVLink_command_ack_message(message.command, result), addr)
            if message.command == mavlink.MAV_CMD_MISSION_START:
                self.mission_started.set()
                self.send_heartbeat(3, addr)  # AUTO, at once, as the daemon does
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self.log.append(f"DEPTH {-message.alt:g}")
        elif kind == "SET_ATTITUDE_TARGET":
            self.log.append("ATTITUDE")
        elif kind == "PARAM_SET":
            self._param_set(message, addr)
        elif kind == "TIMESYNC" and message.tc1 == 0:  # answered, as the daemon does; not logged
            self.send(mavlink.MAVLink_timesync_message(1, message.ts1), addr)

    def _param_set(self, message: Any, addr: tuple[str, int]) -> None:
        """Stores any value of a known parameter but refuses values above 1 as the daemon does
        (PARAM_ERROR, then the old value echoed, then the reason); an unknown name gets
        PARAM_ERROR DOES_NOT_EXIST and no echo."""
        name = message.param_id.split("\0", 1)[0]
        self.log.append(f"PARAM_SET {name} {message.param_value:g}")
        if name not in self.params:
            self.send(mavlink.MAVLink_param_error_message(
                255, 190, name.encode(), -1, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST), addr)
            return
        if message.param_value > 1.0:
            self.send(mavlink.MAVLink_param_error_message(
                255, 190, name.encode(), 0, mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE), addr)
            self.send(mavlink.MAVLink_statustext_message(4, f"{name}: too big".encode()), addr)
        else:
            self.params[name] = message.param_value
        self.send(mavlink.MAVLink_param_value_message(
            name.encode(), self.params[name], mavlink.MAV_PARAM_TYPE_REAL32, len(self.params),
            0), addr)
