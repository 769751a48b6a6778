"""The vehicle the client suites talk to, and a plain MAVLink peer over real UDP.

`SitlVehicle` is `python -m sitl --speedup 1` (the plant and MCU emulator on a real pty, the
daemon `python -m autopilot` on its other end, DESIGN.md section 2) with two `--gcs udpout` URLs on
127.0.0.1: one for the client under test, which listens there as it would for a real vehicle,
and one for an `UdpPeer` the fixture keeps listening, so tests can wait for what the vehicle
says (its HEARTBEAT's mode and armed bit, MISSION_CURRENT ...) independently of the client.

Nothing here sleeps to wait: every wait is on a condition, with a timeout, and fails with what
the runner printed.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import all as apm

from autopilot.core.state import SystemState
from autopilot.model.vehicle import load_vehicle
from sitl.plant import PlantConfig
from sitl.simulated_mcu import SimulatedMcu

ROOT = Path(__file__).resolve().parents[2]
HOST = "127.0.0.1"
STARTUP_TIMEOUT_S = 30.0
"""Wall-clock time the runner has to start the daemon and for its first HEARTBEAT (s)."""
READY_TIMEOUT_S = 20.0
"""Wall-clock time from the first HEARTBEAT until the pre-arm checks pass (s): the simulated
BNO055 reports its accelerometer calibrated after 2 s of vehicle time (sitl.sensors)."""
STOP_TIMEOUT_S = 20.0
"""Wall-clock time the runner has after SIGTERM to stop the daemon and exit (s)."""
RECEIVE_SLICE_S = 0.1
SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01, the zero of MAVLink signing timestamps
ARMED = apm.MAV_MODE_FLAG_SAFETY_ARMED


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing was bound to a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((HOST, 0))
        return int(probe.getsockname()[1])


def from_autopilot(message: Any) -> bool:
    """True for a message from the vehicle's autopilot component (1), not the MCU (158).
    pymavlink leaves the header of a message its dialect lacks (UNKNOWN_<id>) unparsed: the
    component id is then read from the MAVLink 2 frame itself (byte 6)."""
    if message.get_type().startswith("UNKNOWN_"):
        return bool(message.get_msgbuf()[6] == apm.MAV_COMP_ID_AUTOPILOT1)
    return bool(message.get_srcComponent() == apm.MAV_COMP_ID_AUTOPILOT1)


def is_heartbeat(message: Any) -> bool:
    """True for the autopilot's HEARTBEAT."""
    return bool(message.get_type() == "HEARTBEAT" and from_autopilot(message))


def is_link_notice(message: Any) -> bool:
    """True for the vehicle's STATUSTEXT that its MCU link went silent (failsafe or pre-arm):
    in real time on a loaded machine the one reason a ready vehicle refuses to arm here."""
    return bool(message.get_type() == "STATUSTEXT" and "MCU link" in message.text)


class UdpPeer:
    """A MAVLink 2 ground station on a UDP port of 127.0.0.1 (as `udpin:` listens).

    A thread receives datagrams, parses them with pymavlink's `all` dialect (ardupilotmega and
    development: it knows AVAILABLE_MODES, as QGroundControl does) and keeps
    every message, in order, with the wall-clock time it arrived. `send` replies to the address
    the vehicle sends from.

    Args:
        port: the port to bind.
        system_id: this ground station's system id.
        component_id: this ground station's component id.
    """

    def __init__(self, port: int, system_id: int = 255, component_id: int = 190) -> None:
        self.port = port
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind((HOST, port))
        self._socket.settimeout(RECEIVE_SLICE_S)
        self._parser = apm.MAVLink(None)
        self._parser.robust_parsing = True
        self._packer = apm.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._condition = threading.Condition()
        self.messages: list[tuple[float, Any]] = []
        self.vehicle_address: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name=f"udp-peer-{port}",
                                        daemon=True)
        self._thread.start()

    @property
    def mav(self) -> apm.MAVLink:
        """The encoder: `peer.mav.<message>_encode(...)` builds a message to `send`."""
        return self._packer

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data, address = self._socket.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            now = time.monotonic()
            parsed = self._parser.parse_buffer(data) or []
            with self._condition:
                self.vehicle_address = address
                self.messages.extend((now, message) for message in parsed)
                self._condition.notify_all()

    def mark(self) -> int:
        """The number of messages received so far: pass it as `since` to wait for later ones."""
        with self._condition:
            return len(self.messages)

    def send(self, message: Any) -> bytes:
        """Send one message to the vehicle (after it has been heard); returns the frame. A
        signing peer signs with the newest timestamp it has seen, as one pymavlink object
        that both parses and sends (MAVProxy's) does."""
        signing = self._packer.signing
        signing.timestamp = max(signing.timestamp, self._parser.signing.timestamp)
        frame = bytes(message.pack(self._packer))
        self.send_raw(frame)
        return frame

    def send_raw(self, frame: bytes) -> None:
        """Send bytes as they are (a captured frame, again)."""
        with self._condition:
            address = self.vehicle_address
        assert address is not None, "the vehicle has not been heard yet"
        self._socket.sendto(frame, address)

    def sign(self, key: bytes | None, link_id: int = 0) -> None:
        """Sign what this peer sends with `key` (pymavlink's signing, the timestamp from the
        wall clock as MAVProxy takes it) and check the signatures of what it receives; None
        stops both."""
        for mav in (self._packer, self._parser):
            mav.signing.secret_key = key
            mav.signing.sign_outgoing = key is not None
            mav.signing.link_id = link_id
            mav.signing.timestamp = int((time.time() - SIGNING_EPOCH_UNIX_S) * 1e5)

    def wait_for(self, accept: Callable[[Any], bool], timeout_s: float, what: str,
                 since: int = 0) -> tuple[float, Any]:
        """The first message from index `since` on that `accept` takes, and when it came.

        Raises:
            AssertionError: none within timeout_s of wall-clock time.
        """
        _, arrival, message = self.wait_next(accept, timeout_s, what, since)
        return arrival, message

    def wait_next(self, accept: Callable[[Any], bool], timeout_s: float, what: str,
                  since: int = 0) -> tuple[int, float, Any]:
        """As `wait_for`, with the index just after the message, where the next wait starts.

        Raises:
            AssertionError: none within timeout_s of wall-clock time.
        """
        deadline = time.monotonic() + timeout_s
        index = since
        with self._condition:
            while True:
                while index < len(self.messages):
                    arrival, message = self.messages[index]
                    index += 1
                    if accept(message):
                        return index, arrival, message
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no {what} within {timeout_s} s on port {self.port}")
                self._condition.wait(left)

    def received(self, accept: Callable[[Any], bool], since: int = 0) -> list[Any]:
        """Every message from index `since` on that `accept` takes."""
        with self._condition:
            return [m for _, m in self.messages[since:] if accept(m)]

    def close(self) -> None:
        """Stop the thread and close the socket."""
        self._stop.set()
        self._thread.join()
        self._socket.close()


@cache
def compile_plant() -> None:
    """Step a plant once in this process, so that numba has compiled the dynamics and cached them
    (sitl/__pycache__) before a runner in real time starts. A cold cache (a fresh clone, or
    sitl/dynamics.py changed) otherwise makes the runner compile between its first ticks, for
    longer than READY_TIMEOUT_S on a loaded machine, while the test waits on the wall clock:
    the first real-time vehicle of a run would depend on an earlier test having compiled it."""
    mcu = SimulatedMcu(load_vehicle(), PlantConfig(), seed=0)
    state = mcu.state
    mcu.plant.step(state, state.piston_positions_mm, False, SimulatedMcu.TICK_S)


class SitlVehicle:
    """The SITL runner and daemon in real time, its ground-station ports, its files.

    Args:
        data_dir: the daemon's --data-dir (parameters, stored mission).
        log_dir: the daemon's --log-dir; the runner's own output goes to `runner.log` in it.
        extra_args: more runner options (e.g. "--start-depth", "0.5").
    """

    def __init__(self, data_dir: Path, log_dir: Path, extra_args: Sequence[str] = ()) -> None:
        compile_plant()
        self.data_dir = data_dir
        self.log_dir = log_dir
        self.client_port = free_udp_port()
        self.observer = UdpPeer(free_udp_port())
        log_dir.mkdir(parents=True, exist_ok=True)
        self.output_path = log_dir / "runner.log"
        environment = dict(os.environ)
        environment["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(ROOT), environment.get("PYTHONPATH", "")) if p)
        argv = [sys.executable, "-m", "sitl", "--speedup", "1",
                "--gcs", f"udpout:{HOST}:{self.client_port}",
                "--gcs", f"udpout:{HOST}:{self.observer.port}",
                "--data-dir", str(data_dir), "--log-dir", str(log_dir), *extra_args]
        with open(self.output_path, "wb") as output:
            self.process = subprocess.Popen(argv, cwd=ROOT, env=environment, stdout=output,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            start_new_session=True)
        self.exit_status: int | None = None

    @property
    def client_url(self) -> str:
        """Where the client under test listens, in pymavlink's spelling."""
        return f"udpin:{HOST}:{self.client_port}"

    def output(self) -> str:
        """What the runner and daemon printed so far."""
        return self.output_path.read_text(errors="replace")

    def wait_for(self, accept: Callable[[Any], bool], timeout_s: float, what: str,
                 since: int = 0) -> Any:
        """The first message the observer gets (from index `since`) that `accept` takes.

        Raises:
            AssertionError: none within timeout_s; the message carries the runner's output.
        """
        try:
            return self.observer.wait_for(accept, timeout_s, what, since)[1]
        except AssertionError as error:
            status = self.process.poll()
            raise AssertionError(f"{error} (runner exit status {status}); runner output:\n"
                                 f"{self.output()[-4000:]}") from None

    def wait_heartbeat(self) -> Any:
        """The first HEARTBEAT of the autopilot."""
        return self.wait_for(is_heartbeat, STARTUP_TIMEOUT_S, "HEARTBEAT")

    def wait_standby(self) -> Any:
        """The next HEARTBEAT saying STANDBY (started, checks passed, ready to arm), from now on:
        in real time on a loaded machine the MCU link can go silent for the daemon's 100 ms
        and come back, and the vehicle is not ready in between."""
        return self.wait_for(
            lambda m: is_heartbeat(m) and m.system_status == SystemState.STANDBY,
            READY_TIMEOUT_S, "HEARTBEAT with system_status STANDBY", since=self.observer.mark())


    def stop(self) -> int:
        """SIGTERM the runner (it stops the daemon), wait, and return its exit status."""
        if self.exit_status is None:
            if self.process.poll() is None:
                self.process.send_signal(signal.SIGTERM)
            try:
                self.exit_status = self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)  # the session started above
                self.exit_status = self.process.wait()
            self.observer.close()
        return self.exit_status
