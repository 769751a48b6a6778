"""The real daemon as a subprocess on a real pty, with the test playing the MCU.

`McuPlayer` is the MCU: a thread that sends one sensor frame every 20 ms of wall time through
the sitl `McuEmulator` (the MCU's end of the link) and records every command it accepts. The
sensors are simple and exact: level attitude, good calibration, and a pressure that follows
`depth_m` (ramped at 0.5 m/s) with the surface at 101325 Pa, so depth reads back exactly.
`DaemonProcess` starts `python -m autopilot` on the pty's slave with its output in a file, and
kills it if a test leaves it running.
"""

from __future__ import annotations

import math
import os
import select
import signal
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from autopilot.link_contract import ImuCalibration, McuStatus, PistonCommand, SensorFrame
from autopilot.model.hydrostatics import GRAVITY_M_S2
from sitl.mcu_emulator import McuEmulator

ROOT = Path(__file__).resolve().parents[2]
TICK_S = 0.02
SURFACE_PA = 101_325.0
FRESH_WATER_KG_M3 = 997.0  # the WATER_DENSITY default
DEPTH_RAMP_M_PER_TICK = 0.01


class McuPlayer(threading.Thread):
    """The MCU's side of the pty, at 50 Hz wall time."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # kept open: the master never sees EIO between daemon runs
        self.device = os.ttyname(self._slave)
        os.set_blocking(self.master, False)
        self.emulator = McuEmulator(system_id=1)
        self.depth_m = 0.0
        self._depth_now_m = 0.0
        self._lock = threading.Lock()
        self._commands: list[PistonCommand] = []
        self._new_command = threading.Condition(self._lock)
        self._halt = threading.Event()
        self.frames_sent = 0

    def frame(self, tick: int) -> SensorFrame:
        step = max(-DEPTH_RAMP_M_PER_TICK, min(DEPTH_RAMP_M_PER_TICK,
                                               self.depth_m - self._depth_now_m))
        self._depth_now_m += step
        pressure_pa = SURFACE_PA + FRESH_WATER_KG_M3 * GRAVITY_M_S2 * self._depth_now_m
        return SensorFrame(
            tick=tick, mcu_time_us=20_000 * tick, quat_wxyz=(1.0, 0.0, 0.0, 0.0),
            rate_body_rad_s=(0.0, 0.0, 0.0), imu_calib=ImuCalibration(3, 3, 3, 3),
            pressure_pa=pressure_pa, temperature_c=20.0,
            piston_mm=(math.nan, math.nan, math.nan, math.nan), battery_v=16.0, leak=False,
            status=McuStatus.NONE)

    def commands(self) -> list[PistonCommand]:
        with self._lock:
            return list(self._commands)

    def wait_command(self, accept: Callable[[PistonCommand], bool],
                     timeout_s: float = 10.0) -> PistonCommand:
        """The first command received from now on for which `accept(command)` is true."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            seen = len(self._commands)
            while True:
                for command in self._commands[seen:]:
                    if accept(command):
                        return command
                seen = len(self._commands)
                left = deadline - time.monotonic()
                if left <= 0 or not self._new_command.wait(left):
                    raise TimeoutError("no such command from the daemon")

    def run(self) -> None:
        next_s = time.monotonic()
        tick = 0
        while not self._halt.is_set():
            wait_s = next_s - time.monotonic()
            if wait_s <= 0:
                self.emulator.send_sensor_frame(self.frame(tick))
                tick += 1
                self.frames_sent += 1
                next_s += TICK_S
                try:
                    os.write(self.master, self.emulator.data_to_send())
                except BlockingIOError:
                    pass  # nobody reading yet: the frame is lost, as on a real line
                continue
            ready, _, _ = select.select([self.master], [], [], wait_s)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                continue
            before = self.emulator.last_command()
            self.emulator.receive_data(data, time.monotonic())
            after = self.emulator.last_command()
            if after is not None and after is not before:
                with self._lock:
                    self._commands.append(after)
                    self._new_command.notify_all()

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5.0)
        os.close(self.master)
        os.close(self._slave)


class DaemonProcess:
    """`python -m autopilot` with `args`, output in `output`; killed on exit if still running."""

    def __init__(self, args: list[str], output: Path) -> None:
        self.output = output
        self._out = output.open("wb")
        self.process = subprocess.Popen([sys.executable, "-m", "autopilot", *args], cwd=ROOT,
                                        stdout=self._out, stderr=subprocess.STDOUT)

    def __enter__(self) -> DaemonProcess:
        return self

    def terminate(self, timeout_s: float = 15.0) -> int:
        """SIGTERM, then the exit status."""
        self.process.send_signal(signal.SIGTERM)
        return self.process.wait(timeout=timeout_s)

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10.0)
        self._out.close()

    def log(self) -> str:
        return self.output.read_text(errors="replace")
