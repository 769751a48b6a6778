"""MAVProxy's `log` module as the client of the daemon's log protocol, and what MAVProxy says on
connecting (no "fence breach"), against the real daemon on a pty with SITL over real UDP.

The vehicle boots, MAVProxy reboots it (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: the daemon closes
the first run's files and boots again in a new run folder), so the log directory holds one
finished run and the current one: `log list` shows both with their sizes, and `log download`
of the first gives the file on disk byte for byte. (The current log grows by 21 kB/s while it
is downloaded; tests/runtime/test_run_logs.py reads it as it grows.)
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.clients.conftest import StartVehicle
from tests.clients.mavproxy import MavProxy
from tests.clients.vehicle import SitlVehicle, is_heartbeat

CONNECT_TIMEOUT_S = 20.0
REPLY_TIMEOUT_S = 10.0
DOWNLOAD_TIMEOUT_S = 60.0
REBOOT_ATTEMPTS = 10
LIST_TIMEOUT_S = 3.0


@pytest.fixture(scope="module")
def vehicle(start_vehicle: StartVehicle) -> SitlVehicle:
    return start_vehicle()


@pytest.fixture(scope="module")
def mavproxy(vehicle: SitlVehicle, tmp_path_factory: pytest.TempPathFactory
             ) -> Iterator[MavProxy]:
    mavproxy = MavProxy(vehicle.client_url, tmp_path_factory.mktemp("mavproxy"))
    mavproxy.expect(r"Detected vehicle 1:1", CONNECT_TIMEOUT_S)
    mavproxy.expect(r"Saved \d+ parameters to", CONNECT_TIMEOUT_S)
    yield mavproxy
    mavproxy.close()


def _runs(vehicle: SitlVehicle) -> list[Path]:
    return sorted(p for p in vehicle.log_dir.iterdir() if p.is_dir())


def _list(mavproxy: MavProxy, logs: int) -> dict[int, int]:
    """`log list` until it shows `logs` logs (MAVProxy may not have heard the new boot yet):
    id -> size."""
    for _ in range(REBOOT_ATTEMPTS):
        since = mavproxy.command("log list")
        try:
            first = mavproxy.expect(r"Log (\d+)\s+numLogs (\d+) lastLog (\d+) size (\d+)",
                                    LIST_TIMEOUT_S, since)
        except AssertionError:
            continue
        if int(first[2]) == logs:
            return {k: int(mavproxy.expect(rf"Log {k}\s+numLogs {logs} lastLog {logs - 1} "
                                           rf"size (\d+)", REPLY_TIMEOUT_S, since)[1])
                    for k in range(logs)}
    raise AssertionError(f"MAVProxy never listed {logs} logs")


def test_mavproxy_says_no_fence_breach_on_connect(mavproxy: MavProxy) -> None:
    mavproxy.command("status SYS_STATUS")
    mavproxy.expect(r"SYS_STATUS", REPLY_TIMEOUT_S)  # SYS_STATUS has been handled by now
    assert not [line for line in mavproxy.lines if "fence" in line.lower()]


def test_log_list_and_download_through_mavproxy(vehicle: SitlVehicle, mavproxy: MavProxy,
                                                tmp_path: Path) -> None:
    old_address = vehicle.observer.vehicle_address
    mavproxy.command("reboot")
    vehicle.wait_for(lambda m: is_heartbeat(m) and vehicle.observer.vehicle_address
                     != old_address, CONNECT_TIMEOUT_S, "HEARTBEAT of the new boot")
    sizes = _list(mavproxy, 2)
    first, current = _runs(vehicle)
    assert sizes[0] == (first / "log.bin").stat().st_size
    assert sorted(sizes) == [0, 1]

    out = tmp_path / "first.bin"
    since = mavproxy.command(f"log download 0 {out}")
    done = mavproxy.expect(rf"Finished downloading {out} \((\d+) bytes ([\d.]+) seconds, "
                           rf"([\d.]+) kbyte/sec (\d+) retries\)", DOWNLOAD_TIMEOUT_S, since)
    assert out.read_bytes() == (first / "log.bin").read_bytes()
    print(f"MAVProxy downloaded {done[1]} bytes in {done[2]} s: {done[3]} kB/s, "
          f"{done[4]} retries")
