"""The real daemon, a subprocess on a real pty played by the MCU emulator, and a pymavlink
ground station over real UDP: heartbeat, arm, mode, ACKs, UNSUPPORTED, depth; SIGTERM gives
exit 0 with the pistons told to HOLD; the logs are readable; a parameter survives a restart."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader, mavutil

from autopilot.core.state import Mode
from autopilot.link_contract import CommandFlags
from tests.runtime.harness import DaemonProcess, McuPlayer

UNKNOWN_COMMAND = 42_424


@pytest.fixture
def mcu() -> Iterator[McuPlayer]:
    player = McuPlayer()
    player.start()
    yield player
    player.stop()


@pytest.fixture
def gcs(monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    monkeypatch.setenv("MAVLINK20", "1")
    connection = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega",
                                            source_system=255, source_component=190)
    yield connection
    connection.close()


def _port(connection: Any) -> int:
    return int(connection.port.getsockname()[1])


def _wait(gcs: Any, kind: str, accept: Callable[[Any], bool] = lambda m: True,
          timeout_s: float = 10.0) -> Any:
    """The next `kind` message that `accept`s, sending our HEARTBEAT every 0.5 s meanwhile."""
    deadline = time.monotonic() + timeout_s
    next_heartbeat = 0.0
    while time.monotonic() < deadline:
        if time.monotonic() >= next_heartbeat and gcs.clients:
            gcs.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS,
                                   mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            next_heartbeat = time.monotonic() + 0.5
        message = gcs.recv_match(type=kind, blocking=True, timeout=0.1)
        if message is not None and message.get_srcSystem() == 1 and accept(message):
            return message
    raise TimeoutError(f"no {kind} from the vehicle within {timeout_s} s")


def _command(gcs: Any, command: int, *params: float) -> Any:
    values = list(params) + [0.0] * (7 - len(params))
    gcs.mav.command_long_send(1, 1, command, 0, *values)
    return _wait(gcs, "COMMAND_ACK", lambda m: m.command == command)


def _daemon_args(mcu: McuPlayer, gcs: Any, tmp_path: Path) -> list[str]:
    return ["--serial", mcu.device, "--gcs", f"udpout:127.0.0.1:{_port(gcs)}",
            "--data-dir", str(tmp_path / "data"), "--log-dir", str(tmp_path / "logs")]


def test_ground_station_flies_the_real_daemon(mcu: McuPlayer, gcs: Any, tmp_path: Path) -> None:
    with DaemonProcess(_daemon_args(mcu, gcs, tmp_path), tmp_path / "daemon.out") as daemon:
        heartbeat = _wait(gcs, "HEARTBEAT", timeout_s=20.0)
        assert heartbeat.get_srcComponent() == 1
        assert heartbeat.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
        assert heartbeat.autopilot == mavutil.mavlink.MAV_AUTOPILOT_GENERIC
        assert heartbeat.custom_mode == Mode.MANUAL
        assert not heartbeat.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        mcu.wait_command(lambda c: True)  # the control loop answers frames

        ack = _command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, daemon.log()
        _wait(gcs, "HEARTBEAT", lambda m: bool(m.base_mode
                                              & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
        mcu.wait_command(lambda c: bool(c.flags & CommandFlags.ARMED))

        ack = _command(gcs, mavutil.mavlink.MAV_CMD_DO_SET_MODE,
                       mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, float(Mode.ALT_HOLD))
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        _wait(gcs, "HEARTBEAT", lambda m: m.custom_mode == Mode.ALT_HOLD)

        ack = _command(gcs, UNKNOWN_COMMAND)
        assert ack.result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED

        mcu.depth_m = 0.5
        position = _wait(gcs, "GLOBAL_POSITION_INT", lambda m: m.relative_alt < -400)
        assert -600 < position.relative_alt  # mm, on the way to 0.5 m (the estimate may lead)
        settled = _wait(gcs, "GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt + 500) <= 3)
        np.testing.assert_allclose(settled.relative_alt, -500, atol=3)  # mm: depth 0.5 m

        armed_before = mcu.commands()[-1]
        assert armed_before.flags & CommandFlags.ARMED
        assert daemon.terminate() == 0, daemon.log()
    hold = mcu.commands()[-1]
    assert hold.flags & CommandFlags.HOLD and not hold.flags & CommandFlags.ARMED
    assert hold.tick > armed_before.tick
    assert "pistons told to HOLD" in daemon.log()

    (run_dir,) = (tmp_path / "logs").iterdir()
    tlog = mavutil.mavlink_connection(str(run_dir / "gcs.tlog"), dialect="ardupilotmega")
    seen: set[tuple[str, int]] = set()
    while (message := tlog.recv_match(blocking=False)) is not None:
        seen.add((message.get_type(), message.get_srcSystem()))
    assert {("HEARTBEAT", 1), ("HEARTBEAT", 255), ("COMMAND_LONG", 255),
            ("COMMAND_ACK", 1), ("GLOBAL_POSITION_INT", 1)} <= seen

    binlog = DFReader.DFReader_binary(str(run_dir / "log.bin"))
    ticks, depths, commands = [], [], []
    while (message := binlog.recv_match(type=["MCU", "EST", "CMD"])) is not None:
        kind = message.get_type()
        if kind == "MCU":
            ticks.append(message.Tick)
        elif kind == "EST":
            depths.append(message.Depth)
        else:
            commands.append(message)
    assert len(ticks) == len(depths) == len(commands) >= 50
    assert np.all(np.diff(ticks) >= 1)  # in order, none twice
    np.testing.assert_allclose(depths[-1], 0.5, atol=0.005)
    assert binlog.params["DEPTH_P"] > 0  # the parameters are in the log
    held = commands[ticks.index(hold.tick)]  # the log has what was sent
    assert held.Flags == int(CommandFlags.HOLD)
    np.testing.assert_allclose([held.FL, held.BL, held.BR, held.FR], hold.target_mm, atol=1e-3)

    records = [json.loads(line) for line in (run_dir / "pm.jsonl").read_text().splitlines()]
    assert records[-1]["type"] == "RUN"
    assert records[-1]["ticks"] == len(ticks)
    assert records[-2]["type"] == "PM" and records[-2]["crc_errors"] == 0


def test_parameter_set_over_mavlink_survives_a_restart(mcu: McuPlayer, gcs: Any,
                                                      tmp_path: Path) -> None:
    args = _daemon_args(mcu, gcs, tmp_path)
    with DaemonProcess(args, tmp_path / "first.out") as daemon:
        _wait(gcs, "HEARTBEAT", timeout_s=20.0)
        gcs.mav.param_set_send(1, 1, b"DEPTH_P", 42.5, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        echo = _wait(gcs, "PARAM_VALUE", lambda m: m.param_id == "DEPTH_P")
        assert echo.param_value == 42.5
        assert daemon.terminate() == 0, daemon.log()
    stored = json.loads((tmp_path / "data" / "params.json").read_text())
    assert stored["params"]["DEPTH_P"] == 42.5

    with DaemonProcess(args, tmp_path / "second.out") as daemon:
        _wait(gcs, "HEARTBEAT", timeout_s=20.0)
        gcs.mav.param_request_read_send(1, 1, b"DEPTH_P", -1)
        value = _wait(gcs, "PARAM_VALUE", lambda m: m.param_id == "DEPTH_P")
        assert value.param_value == 42.5
        assert daemon.terminate() == 0, daemon.log()
    assert len(list((tmp_path / "logs").iterdir())) == 2  # one folder per run
