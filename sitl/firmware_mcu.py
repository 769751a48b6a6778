"""The real firmware as the MCU in SITL (`reefglider-sitl --mcu firmware`).

`FirmwareMcu` has the interface of `sitl.mcu_emulator.McuEmulator` that `Simulation` uses, but
the MCU is the firmware core built for Linux (firmware/host, `reefglider-mcu-host`), in its own
process:

- Its link is a real serial device: a second raw pty whose slave the firmware opens, exactly as
  it opens the Teensy's USB serial. The runner relays: the firmware's bytes go from this pty's
  master through the link faults (`FaultyLine`) to the daemon's pty, and the daemon's bytes are
  written here unchanged.
- Its hardware is the plant, over a SOCK_SEQPACKET socket (firmware/host/plant_protocol.hpp): at
  each tick `send_sensor_frame` sends the plant's readings and the tick's time, the firmware runs
  its tick (register-level sensor models turn the readings into what the chips would answer),
  and answers with its PWM outputs and counters. The plant's clock drives the firmware's ticks.
- When received command bytes change something, the firmware reports it on the socket; the
  runner calls `poll_reports` when the socket is readable, so lockstep sees the command arrive.

The PWM widths go back to the plant through the vehicle file's stroke mapping; 0 us on every
output (HOLD without feedback) stops the motors.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import select
import shutil
import socket
import struct
import subprocess
import sys
import tty
from dataclasses import astuple
from pathlib import Path

from autopilot.link_contract import CommandFlags, McuStatus, PistonCommand, SensorFrame
from autopilot.model.vehicle import VehicleModel, pwm_us_to_stroke
from autopilot.protocol.mcu_link import LinkStats, McuLink

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE_DIR = ROOT / "firmware"
BUILD_DIR = ROOT / "build" / "firmware"
BINARY_NAME = "reefglider-mcu-host"
BINARY_ENV = "REEFGLIDER_MCU_HOST"
TICK_REQUEST = struct.Struct("<BBxxIQ4f3f4B2f4ff")
REPORT = struct.Struct("<4I2Q4I4fI10I2I")
REPORT_TICK, REPORT_SERIAL = 1, 2
REPLY_TIMEOUT_S = 5.0
"""Wall-clock time the firmware has to answer a tick (it takes microseconds)."""
_IMU_DEAD, _BARO_DEAD, _LEAK = 1, 2, 4


class FirmwareError(RuntimeError):
    """The host firmware could not be built, started, or stopped answering."""


def _sources_newer_than(binary: Path) -> bool:
    built = binary.stat().st_mtime
    sources = [*(FIRMWARE_DIR / "core").iterdir(), *(FIRMWARE_DIR / "host").iterdir(),
               FIRMWARE_DIR / "CMakeLists.txt",
               ROOT / "autopilot" / "protocol" / "dialect" / "reefglider_mcu.xml"]
    return any(path.stat().st_mtime > built for path in sources)


def find_or_build_binary() -> Path:
    """The host firmware: $REEFGLIDER_MCU_HOST, or build/firmware's, (re)built with CMake when
    missing or older than its sources.

    Raises:
        FirmwareError: it cannot be found or built (the reason and the build's output given).
    """
    given = os.environ.get(BINARY_ENV)
    if given:
        path = Path(given)
        if not os.access(path, os.X_OK):
            raise FirmwareError(f"${BINARY_ENV} names {path}, which is not an executable")
        return path
    binary = BUILD_DIR / BINARY_NAME
    if binary.exists() and not _sources_newer_than(binary):
        return binary
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with (BUILD_DIR / ".build-lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # runs started together build once, one at a time
        if not binary.exists() or _sources_newer_than(binary):
            _build()
    return binary


def _build() -> None:
    """CMake's configure and build of the host firmware in BUILD_DIR.

    Raises:
        FirmwareError: cmake is missing or the build failed (its output given).
    """
    cmake = shutil.which("cmake") or str(Path(sys.executable).parent / "cmake")
    steps = ([cmake, "-S", str(FIRMWARE_DIR), "-B", str(BUILD_DIR),
              f"-DPython3_EXECUTABLE={sys.executable}"],
             [cmake, "--build", str(BUILD_DIR), "--target", BINARY_NAME, "-j2"])
    for step in steps:
        try:
            done = subprocess.run(step, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise FirmwareError(f"cannot build the host firmware: {exc} (install the test "
                                "extra's cmake, or run make firmware)") from exc
        if done.returncode != 0:
            raise FirmwareError(f"building the host firmware failed ({' '.join(step)}):\n"
                                f"{done.stdout}{done.stderr}")


class FirmwareMcu:
    """The host firmware process as the MCU's end of the link.

    Args:
        binary: the `reefglider-mcu-host` executable.
        model: the vehicle (its PWM limits go to the firmware and map its outputs back).
        system_id: the vehicle's MAVLink system id.

    Raises:
        FirmwareError: the process could not be started.
    """

    def __init__(self, binary: Path, model: VehicleModel, *, system_id: int = 1) -> None:
        self._model = model
        master, slave = os.openpty()
        tty.setraw(slave)
        self.serial_path = os.ttyname(slave)
        os.close(slave)
        os.set_blocking(master, False)
        self._master = master
        self._socket, self._theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        actuator = model.actuator
        self._argv = [str(binary), "--serial", self.serial_path,
                      "--plant-fd", str(self._theirs.fileno()), "--sysid", str(system_id),
                      "--pwm-min", str(actuator.pwm_min_us), "--pwm-max", str(actuator.pwm_max_us)]
        self._process: subprocess.Popen[bytes] | None = None
        self._outbox: list[bytes] = []
        self._last_tick: int | None = None
        self._last_bytes = b""
        self._last_pistons: tuple[float, ...] = (50.0, 50.0, 50.0, 50.0)
        self._report: tuple[int | float, ...] | None = None
        self._earlier_boots = LinkStats()
        self._start()

    def _start(self) -> None:
        try:
            self._process = subprocess.Popen(self._argv, pass_fds=(self._theirs.fileno(),))
        except OSError as exc:
            self.close()
            raise FirmwareError(f"cannot start {self._argv[0]}: {exc}") from exc

    def reboot(self) -> None:
        """The microcontroller restarts: the firmware process is killed and started again (its
        tick, clock, command and watchdog back to their boot state). The counters reported
        by `stats` carry on across boots, as the emulator's do."""
        if self._process is not None:
            self._process.kill()
            self._process.wait()
        self._earlier_boots = self.stats
        self.poll_reports()  # whatever the old process said last is of no use now
        self._report = None
        self._last_tick = None
        self._start()

    @property
    def pid(self) -> int:
        """The firmware process's id."""
        return 0 if self._process is None else self._process.pid

    def fileno(self) -> int:
        """The plant socket, readable when the firmware has reported (call `poll_reports`)."""
        return self._socket.fileno()

    def send_sensor_frame(self, frame: SensorFrame) -> None:
        """Run the firmware's tick on these readings; its bytes go to `data_to_send`.

        The same tick again (the runner's start-up repeat) sends the same bytes again.

        Raises:
            FirmwareError: the firmware did not answer.
        """
        if frame.tick == self._last_tick:
            self._outbox.append(self._last_bytes)
            return
        faults = ((_IMU_DEAD if frame.status & McuStatus.IMU_FAULT else 0)
                  | (_BARO_DEAD if frame.status & McuStatus.BARO_FAULT else 0)
                  | (_LEAK if frame.leak else 0))
        c = frame.imu_calib
        request = TICK_REQUEST.pack(
            1, faults, 0, frame.mcu_time_us, *frame.quat_wxyz, *frame.rate_body_rad_s,
            c.system, c.gyro, c.accel, c.mag, frame.pressure_pa, frame.temperature_c,
            *frame.piston_mm, frame.battery_v)
        try:
            self._socket.send(request)
        except OSError as exc:
            raise FirmwareError(f"the host firmware has gone: {exc}") from exc
        report = self._await_report(REPORT_TICK)
        data = self._read_serial(int(report[3]))
        self._last_tick, self._last_bytes = frame.tick, data
        self._last_pistons = frame.piston_mm
        self._outbox.append(data)

    def data_to_send(self) -> bytes:
        """The firmware's serial bytes since the previous call (drained)."""
        data = b"".join(self._outbox)
        self._outbox.clear()
        return data

    def receive_data(self, data: bytes, now: float) -> None:
        """Bytes from the daemon: onto the firmware's serial line (now: the firmware's own).

        Raises:
            FirmwareError: the firmware has not read its line for REPLY_TIMEOUT_S.
        """
        del now
        view = memoryview(data)
        while view:
            try:
                written = os.write(self._master, view)
            except BlockingIOError:
                _, writable, _ = select.select([], [self._master], [], REPLY_TIMEOUT_S)
                if not writable:
                    raise FirmwareError("the host firmware stopped reading its serial line "
                                        f"for {REPLY_TIMEOUT_S:g} s") from None
                continue
            view = view[written:]

    def poll_reports(self) -> None:
        """Take the reports waiting on the socket (the firmware handled serial input)."""
        while True:
            try:
                packet = self._socket.recv(REPORT.size, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return
            if len(packet) != REPORT.size:
                return
            self._report = REPORT.unpack(packet)

    def effective_targets(
        self, now: float
    ) -> tuple[tuple[float, float, float, float], CommandFlags, bool]:
        """What the firmware's outputs drive the pistons to: the PWM widths through the vehicle
        file's mapping (HOLD when every output is off), and its watchdog."""
        del now
        report = self._require_report()
        pulses = [int(p) for p in report[6:10]]
        watchdog = bool(int(report[1]) & 1)
        if not any(pulses):
            return self._hold_positions(), CommandFlags.HOLD, watchdog
        t = [pwm_us_to_stroke(self._model, p) for p in pulses]
        return (t[0], t[1], t[2], t[3]), CommandFlags.NONE, watchdog

    def last_command(self) -> PistonCommand | None:
        """The command in force at the firmware, or None before the first."""
        if self._report is None or not int(self._report[1]) & 2:
            return None
        r = self._report
        targets = tuple(float(v) for v in r[10:14])
        return PistonCommand(tick=int(r[4]), target_mm=(targets[0], targets[1], targets[2],
                                                        targets[3]),
                             flags=CommandFlags(int(r[14])))

    @property
    def watchdog_active(self) -> bool:
        """The firmware's watchdog, as last reported."""
        return self._report is None or bool(int(self._report[1]) & 1)

    @property
    def stats(self) -> LinkStats:
        """The firmware's link counters, as last reported."""
        base = self._earlier_boots
        if self._report is None:
            return base
        now = [int(v) for v in self._report[15:24]]
        return LinkStats(*(a + b for a, b in zip(astuple(base), now, strict=True)))

    @property
    def tx_dropped_bytes(self) -> int:
        """Bytes the firmware's serial port would not take."""
        return 0 if self._report is None else int(self._report[24])

    def close(self) -> None:
        """Stop the firmware (it exits when its plant socket closes) and close the pty."""
        self._socket.close()
        self._theirs.close()
        process = self._process
        if process is not None:
            try:
                process.wait(timeout=REPLY_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        with contextlib.suppress(OSError):
            os.close(self._master)

    def wait_for_command(self, tick: int) -> None:
        """Block until the firmware has taken a command for tick (or a later one).

        Raises:
            FirmwareError: it did not report one in time.
        """
        while (last := self.last_command()) is None or last.tick < tick:
            self._await_report(REPORT_SERIAL)

    def _hold_positions(self) -> tuple[float, float, float, float]:
        """Targets to go with HOLD (which the plant ignores): the last readings, finite."""
        p = tuple(50.0 if math.isnan(v) else v for v in self._last_pistons)
        return p[0], p[1], p[2], p[3]

    def _require_report(self) -> tuple[int | float, ...]:
        if self._report is None:
            raise FirmwareError("the host firmware has not reported yet")
        return self._report

    def _await_report(self, kind: int) -> tuple[int | float, ...]:
        while True:
            ready, _, _ = select.select([self._socket], [], [], REPLY_TIMEOUT_S)
            if not ready:
                raise FirmwareError(f"the host firmware did not answer within "
                                    f"{REPLY_TIMEOUT_S:g} s")
            packet = self._socket.recv(REPORT.size)
            if len(packet) != REPORT.size:
                code = None if self._process is None else self._process.poll()
                raise FirmwareError(f"the host firmware has gone (exit status {code})")
            self._report = REPORT.unpack(packet)
            if int(self._report[0]) == kind:
                return self._report

    def _read_serial(self, count: int) -> bytes:
        """Exactly count bytes from the firmware's serial line (already written by it)."""
        chunks: list[bytes] = []
        missing = count
        while missing > 0:
            ready, _, _ = select.select([self._master], [], [], REPLY_TIMEOUT_S)
            if not ready:
                raise FirmwareError(f"the host firmware's {count} serial bytes did not arrive")
            chunk = os.read(self._master, missing)
            chunks.append(chunk)
            missing -= len(chunk)
        return b"".join(chunks)


class HeldTargets:
    """`--open-loop` through the firmware: each frame the firmware sends is answered at once
    with the held targets, as a daemon that never changes its mind would (an McuEnd for
    `Simulation`, over a `FirmwareMcu`). The pistons then follow the firmware's PWM.

    Args:
        firmware: the host firmware.
        targets_mm: the held targets (mm, FL BL BR FR).
        system_id: the vehicle's MAVLink system id.
    """

    def __init__(self, firmware: FirmwareMcu, targets_mm: tuple[float, float, float, float],
                 *, system_id: int = 1) -> None:
        self._firmware = firmware
        self._targets = targets_mm
        self._link = McuLink(system_id=system_id)

    @property
    def stats(self) -> LinkStats:
        """The firmware's counters."""
        return self._firmware.stats

    def send_sensor_frame(self, frame: SensorFrame) -> None:
        """The firmware's tick, then the command for it, taken before this returns."""
        self._firmware.send_sensor_frame(frame)
        self._link.send_command(PistonCommand(frame.tick, self._targets, CommandFlags.ARMED))
        self._firmware.receive_data(self._link.data_to_send(), 0.0)
        self._firmware.wait_for_command(frame.tick)

    def data_to_send(self) -> bytes:
        """The firmware's frames (nobody reads them in open loop)."""
        return self._firmware.data_to_send()

    def receive_data(self, data: bytes, now: float) -> None:
        """Bytes for the firmware's serial line."""
        self._firmware.receive_data(data, now)

    def effective_targets(
        self, now: float
    ) -> tuple[tuple[float, float, float, float], CommandFlags, bool]:
        """What the firmware's outputs drive the pistons to."""
        return self._firmware.effective_targets(now)

    def last_command(self) -> PistonCommand | None:
        """The command in force at the firmware."""
        return self._firmware.last_command()

    def reboot(self) -> None:
        """The firmware restarts."""
        self._firmware.reboot()
