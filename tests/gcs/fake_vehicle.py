"""A small vehicle on loopback UDP for the tool tests: heartbeat, missions, parameters, commands.

It answers the way reference sections 3-5 say a vehicle must (requests addressed to the sender,
MISSION_REQUEST_INT, PARAM_VALUE echo with PARAM_ERROR on refusal), in a thread that waits on
its socket with a short time-out and never sleeps.
"""

from __future__ import annotations

import socket
import threading
from dataclasses import dataclass, field

from gcs_scripts.link import mavlink

SUPPORTED = {19, 30, 112, 115, 177, 178, 42703}


@dataclass
class VehicleState:
    """What the fake vehicle stores; tests read and seed it."""

    mission: list[mavlink.MAVLink_mission_item_int_message] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=lambda: {
        "MIS_END_ACTION": 1.0, "DEPTH_KP": 0.8, "MAX_DEPTH": 12.0, "SYSID_THISMAV": 1.0})
    limits: dict[str, tuple[float, float]] = field(default_factory=lambda: {
        "MAX_DEPTH": (0.0, 20.0)})
    read_only: frozenset[str] = frozenset({"SYSID_THISMAV"})
    armed: bool = False
    custom_mode: int = 19
    refuse_arm: str = ""
    send_param_error: bool = True  # False: refuse a PARAM_SET only by echoing the old value
    logs: list[bytes] = field(default_factory=list)  # served by the log protocol, id = index
    lose_chunks: set[int] = field(default_factory=set)  # LOG_DATA at these offsets/90, once


class FakeVehicle:
    """Start with `with FakeVehicle() as v:`; connect the tool to `v.url`."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.url = f"udpout:127.0.0.1:{self.sock.getsockname()[1]}"
        self.state = VehicleState()
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self._peer: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._upload: list[mavlink.MAVLink_mission_item_int_message] | None = None
        self._count = 0

    def __enter__(self) -> FakeVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.sock.close()

    def _send(self, msg: mavlink.MAVLink_message) -> None:
        if self._peer is not None:
            self.sock.sendto(msg.pack(self.mav), self._peer)
            self.mav.seq = (self.mav.seq + 1) % 256

    def _heartbeat(self) -> None:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.state.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        self._send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE,
                                             mavlink.MAV_AUTOPILOT_GENERIC, base,
                                             self.state.custom_mode, mavlink.MAV_STATE_STANDBY))
        self._send(self.mav.vfr_hud_encode(0.0, 0.0, 17, 0, -0.4, 0.0))  # not shown by monitor
        self._send(self.mav.attitude_encode(0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0))

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, self._peer = self.sock.recvfrom(4096)
            except TimeoutError:
                continue
            for msg in self.mav.parse_buffer(data) or []:
                self._handle(msg)

    def _param(self, name: str) -> mavlink.MAVLink_message:
        names = sorted(self.state.params)
        return self.mav.param_value_encode(name.encode(), self.state.params[name],
                                           mavlink.MAV_PARAM_TYPE_REAL32, len(names),
                                           names.index(name))

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        kind, st = msg.get_type(), self.state
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            self._heartbeat()
        elif kind == "MISSION_COUNT":
            self._upload, self._count = [], msg.count
            self._send(self.mav.mission_request_int_encode(*src, 0, 0))
        elif kind == "MISSION_ITEM_INT" and self._upload is not None:
            if msg.seq != len(self._upload):
                self._send(self.mav.mission_request_int_encode(*src, len(self._upload), 0))
                return
            if msg.command not in SUPPORTED:
                self._upload = None
                self._send(self.mav.mission_ack_encode(*src, mavlink.MAV_MISSION_UNSUPPORTED, 0))
                return
            self._upload.append(msg)
            if len(self._upload) < self._count:
                self._send(self.mav.mission_request_int_encode(*src, len(self._upload), 0))
            else:
                st.mission, self._upload = self._upload, None
                self._send(self.mav.mission_ack_encode(*src, mavlink.MAV_MISSION_ACCEPTED, 0))
        elif kind == "MISSION_REQUEST_LIST":
            self._send(self.mav.mission_count_encode(*src, len(st.mission), 0))
        elif kind == "MISSION_REQUEST_INT":
            m = st.mission[msg.seq]
            self._send(self.mav.mission_item_int_encode(
                *src, m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                m.param3, m.param4, m.x, m.y, m.z, 0))
        elif kind == "MISSION_CLEAR_ALL":
            st.mission = []
            self._send(self.mav.mission_ack_encode(*src, mavlink.MAV_MISSION_ACCEPTED, 0))
        elif kind == "PARAM_REQUEST_LIST":
            for name in sorted(st.params):
                self._send(self._param(name))
        elif kind == "PARAM_REQUEST_READ":
            name = msg.param_id if msg.param_index < 0 else sorted(st.params)[msg.param_index]
            if name in st.params:
                self._send(self._param(name))
            else:
                self._send(self.mav.param_error_encode(*src, name.encode(), -1,
                                                       mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST))
        elif kind == "PARAM_SET":
            self._param_set(msg, src)
        elif kind == "COMMAND_LONG":
            self._command(msg, src)
        elif kind == "LOG_REQUEST_LIST":
            for k, log in enumerate(st.logs):
                self._send(self.mav.log_entry_encode(k, len(st.logs), len(st.logs) - 1,
                                                     1_797_000_000 + k, len(log)))
            if not st.logs:
                self._send(self.mav.log_entry_encode(0, 0, 0, 0, 0))
        elif kind == "LOG_REQUEST_DATA":
            self._log_data(msg.id, msg.ofs, msg.count)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT" and st.custom_mode in (2, 4):
            self._send(self.mav.position_target_global_int_encode(
                0, msg.coordinate_frame, msg.type_mask, 0, 0, msg.alt, 0, 0, 0, 0, 0, 0, 0, 0))
        elif kind == "SET_ATTITUDE_TARGET" and st.custom_mode in (2, 4):
            self._send(self.mav.attitude_target_encode(0, msg.type_mask, msg.q, 0, 0, 0, 0))

    def _log_data(self, log_id: int, offset: int, count: int) -> None:
        st = self.state
        if log_id >= len(st.logs):
            self._send(self.mav.log_data_encode(log_id, offset, 0, [0] * 90))
            return
        log = st.logs[log_id]
        end = min(len(log), offset + count)
        while True:
            chunk = log[offset:min(end, offset + 90)]
            if offset // 90 in st.lose_chunks:
                st.lose_chunks.discard(offset // 90)
            else:
                self._send(self.mav.log_data_encode(log_id, offset, len(chunk),
                                                    list(chunk.ljust(90, b"\0"))))
            offset += len(chunk)
            if len(chunk) < 90 or offset >= end:
                break

    def _param_set(self, msg: mavlink.MAVLink_message, src: tuple[int, int]) -> None:
        st, name = self.state, msg.param_id
        if name not in st.params:
            self._send(self.mav.param_error_encode(*src, name.encode(), -1,
                                                   mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST))
            return
        low, high = st.limits.get(name, (-1e9, 1e9))
        error = (mavlink.MAV_PARAM_ERROR_READ_ONLY if name in st.read_only else
                 mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
                 if not low <= msg.param_value <= high else None)
        if error is None:
            st.params[name] = msg.param_value
        self._send(self._param(name))  # the echo: the new value, or the old one on refusal
        if error is not None and st.send_param_error:
            self._send(self.mav.param_error_encode(*src, name.encode(),
                                                   sorted(st.params).index(name), error))

    def _command(self, msg: mavlink.MAVLink_message, src: tuple[int, int]) -> None:
        st, result = self.state, mavlink.MAV_RESULT_ACCEPTED
        if msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if st.refuse_arm and msg.param1 == 1:
                self._send(self.mav.statustext_encode(mavlink.MAV_SEVERITY_CRITICAL,
                                                      st.refuse_arm.encode()))
                result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                st.armed = msg.param1 == 1
        elif msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            st.custom_mode = int(msg.param2)
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self._send(self.mav.command_ack_encode(msg.command, result, 0, 0, *src))
        self._heartbeat()
