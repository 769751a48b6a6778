"""The daemon's control loop against SITL: real time under ground-station load, and lockstep.

Both runs start the real daemon (`python -m autopilot`) on a real pty whose other end this
script plays: `sitl.simulated_mcu.SimulatedMcu` is the plant and its sensors, and
`sitl.mcu_emulator.McuEmulator` the MCU's end of the link (framing, command checks, watchdog).
A pymavlink ground station on real UDP sends heartbeats, asks for every stream at 10 Hz
(REQUEST_DATA_STREAM) and ATTITUDE at 50 Hz (SET_MESSAGE_INTERVAL), arms, selects ALT_HOLD and
sets a 0.5 m depth target, as an operator's laptop would (arming is forced: the simulated BNO055
starts uncalibrated, and this measures the loop, not the pre-arm checks).

- Real time: one frame every 20 ms of wall time. Printed: ticks, late ticks (the daemon's PM
  record: more than 10 ms from frame to command) and missed ones, the daemon's own
  frame-to-command latency p50/p99/max, the round trip seen from the MCU's side of the pty
  (frame written to command read) p50/p99/max, the daemon's CPU (% of one core, from
  /proc/PID/stat) and its RSS (first and last PM record, MB).
- Lockstep: frame n+1 only after the command for frame n, as `--speedup max` runs. Printed: the
  real-time factor of plant plus daemon (plus the telemetry it sends meanwhile).
- A yardstick that does not depend on the machine: the cost of one pymavlink encode plus one
  parse of a sensor frame, measured in this process during the run (before and after the
  real-time run; the smaller median of the two). The daemon's CPU per tick and its latencies
  are printed also as multiples of it.

`--realtime PRIORITY` starts the real-time run's daemon with `--realtime PRIORITY` (SCHED_FIFO,
as deploy/reefglider-autopilot.service runs it on the vehicle), so that what the figures show
is the daemon's work rather than the machine's other load.

`--profile FILE` runs the daemon under pyinstrument and writes its text profile to FILE when
the daemon exits (the figures of such a run include the profiler's overhead).

Usage:
    python bench/loop.py                 # 10 minutes real time, then 60 s of vehicle time lockstep
    python bench/loop.py --minutes 2
    python bench/loop.py --smoke         # a few seconds of each; for tests/bench/
    python bench/loop.py --minutes 1 --profile daemon-profile.txt
    python bench/loop.py --realtime 12   # as the vehicle runs it
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tty
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["MAVLINK20"] = "1"

from pymavlink import DFReader, mavutil  # noqa: E402

from autopilot.core.state import Mode  # noqa: E402
from autopilot.model.vehicle import load_vehicle  # noqa: E402
from autopilot.protocol.dialect import reefglider_mcu  # noqa: E402
from autopilot.protocol.mcu_link import sensor_frame_to_message  # noqa: E402
from sitl.mcu_emulator import McuEmulator  # noqa: E402
from sitl.plant import PlantConfig  # noqa: E402
from sitl.simulated_mcu import SimulatedMcu  # noqa: E402

TICK_S = 0.02
START_TIMEOUT_S = 30.0
TARGET_DEPTH_M = 0.5
MODE_RETRY_S = 15.0
FORCE_ARM = 21196.0  # the simulated BNO055 starts uncalibrated; this measures the loop, not arming
CLOCK_TICKS_S = os.sysconf("SC_CLK_TCK")


@dataclass
class Pty:
    """A raw pty; the slave stays open here so the master never reads EIO."""

    master: int
    slave: int
    path: str

    @classmethod
    def open(cls) -> Pty:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        return cls(master, slave, os.ttyname(slave))

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except BlockingIOError:
            pass  # nobody reads yet: the frame is lost, as on a real line

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self.master], [], [], max(0.0, timeout_s))
        if not ready:
            return b""
        try:
            return os.read(self.master, 65536)
        except BlockingIOError:
            return b""

    def close(self) -> None:
        os.close(self.master)
        os.close(self.slave)


class GroundStation(threading.Thread):
    """A pymavlink ground station: heartbeats at 1 Hz, telemetry requested, messages counted."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega",
                                               source_system=255, source_component=190)
        self.port = int(self.conn.port.getsockname()[1])
        self.messages = 0
        self.heartbeat = threading.Event()
        self.acks: dict[int, int] = {}
        self.texts: list[str] = []
        self._halt = threading.Event()
        self._lock = threading.Lock()

    def run(self) -> None:
        next_heartbeat = 0.0
        while not self._halt.is_set():
            now = time.monotonic()
            if now >= next_heartbeat and self.conn.clients:
                self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS,
                                             mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                next_heartbeat = now + 1.0
            message = self.conn.recv_match(blocking=True, timeout=0.1)
            if message is None or message.get_srcSystem() != 1:
                continue
            self.messages += 1
            kind = message.get_type()
            if kind == "HEARTBEAT":
                self.heartbeat.set()
            elif kind == "STATUSTEXT":
                self.texts.append(message.text)
            elif kind == "COMMAND_ACK":
                with self._lock:
                    self.acks[message.command] = message.result

    def command(self, command: int, *params: float, timeout_s: float = 5.0) -> int:
        """Send COMMAND_LONG and wait for its ACK; returns MAV_RESULT."""
        with self._lock:
            self.acks.pop(command, None)
        values = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, command, 0, *values)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if command in self.acks:
                    return self.acks[command]
            time.sleep(0.01)  # polling a thread's result; the ACK itself is not timed
        raise TimeoutError(f"no COMMAND_ACK for {command}")

    def fly(self) -> None:
        """Telemetry requests, arm (forced), ALT_HOLD, depth target."""
        mav = self.conn.mav
        mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        self.command(mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                     mavutil.mavlink.MAVLINK_MSG_ID_ATTITUDE, 20_000)
        accepted = mavutil.mavlink.MAV_RESULT_ACCEPTED
        if self.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, FORCE_ARM) != accepted:
            print(f"warning: arming refused: {self.texts[-3:]}", file=sys.stderr)
        deadline = time.monotonic() + MODE_RETRY_S
        while self.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE,
                           mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                           float(Mode.ALT_HOLD)) != accepted:
            if time.monotonic() > deadline or self._halt.is_set():
                print(f"warning: ALT_HOLD refused: {self.texts[-3:]}", file=sys.stderr)
                return
            self._halt.wait(0.5)  # the simulated IMU is healthy a few seconds after power-up
        mav.set_position_target_global_int_send(
            0, 1, 1, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000_1111_1111_1011,
            0, 0, -TARGET_DEPTH_M, 0, 0, 0, 0, 0, 0, 0, 0)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5.0)
        self.conn.close()


class Daemon:
    """The daemon subprocess on `pty`, sending to `gcs_port`, with its files in `work`."""

    def __init__(self, pty: Pty, gcs_port: int, work: Path, profile: Path | None,
                 options: Sequence[str] = ()) -> None:
        self.work = work
        self._out = (work / "daemon.out").open("wb")
        self.last_tick: dict[str, float] = {}
        profiler = [] if profile is None else [
            "-m", "pyinstrument", "--renderer", "text", "--outfile", str(profile.resolve())]
        self.process = subprocess.Popen(
            [sys.executable, *profiler, "-m", "autopilot", "--serial", pty.path,
             "--gcs", f"udpout:127.0.0.1:{gcs_port}", "--data-dir", str(work / "data"),
             "--log-dir", str(work / "logs"), *options],
            cwd=ROOT, stdout=self._out, stderr=subprocess.STDOUT)

    def preemptions(self) -> int:
        """Involuntary context switches so far: times the kernel took the CPU away."""
        with open(f"/proc/{self.process.pid}/status") as status:
            for line in status:
                if line.startswith("nonvoluntary_ctxt_switches:"):
                    return int(line.split()[1])
        return 0

    def cpu_s(self) -> float:
        with open(f"/proc/{self.process.pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_S

    def stop(self, mcu: Mcu) -> list[dict[str, Any]]:
        """SIGTERM while `mcu` keeps ticking (the daemon answers a frame with HOLD); the PM
        records it wrote."""
        self.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 30.0
        while self.process.poll() is None and time.monotonic() < deadline:
            mcu.send_frame()
            mcu.await_command(time.monotonic() + TICK_S)
            mcu.step()
        status = self.process.wait(timeout=5.0)
        self._out.close()
        if status != 0:
            raise RuntimeError(f"daemon exited {status}: {(self.work / 'daemon.out').read_text()}")
        (run_dir,) = (self.work / "logs").iterdir()
        binlog = DFReader.DFReader_binary(str(run_dir / "log.bin"))
        while binlog.recv_match(type=["STAT", "EST", "TARG"]) is not None:
            pass
        last = binlog.messages
        self.last_tick = {"mode": last["STAT"].Mode, "armed": last["STAT"].Armed,
                          "depth_m": last["EST"].Depth, "target_depth_m": last["TARG"].Depth}
        return [json.loads(line) for line in (run_dir / "pm.jsonl").read_text().splitlines()]

    def describe_last_tick(self) -> str:
        """Mode, depth and target of the last tick the daemon logged."""
        tick = self.last_tick
        return (f"mode {Mode(int(tick['mode'])).name}, armed {int(tick['armed'])}, depth "
                f"{tick['depth_m']:.3f} m, target {tick['target_depth_m']:.3f} m")


class Mcu:
    """The plant and the MCU's end of the link on the pty."""

    def __init__(self, pty: Pty) -> None:
        self.pty = pty
        self.sim = SimulatedMcu(load_vehicle(), PlantConfig(), seed=1)
        self.emulator = McuEmulator(system_id=1)
        self.round_trips_s: list[float] = []
        self.unanswered = 0
        self._last_now_s = 0.0

    def _now(self, now_s: float | None) -> float:
        """The MCU's clock: wall time, or the lockstep's vehicle time; never backwards."""
        self._last_now_s = max(self._last_now_s, time.monotonic() if now_s is None else now_s)
        return self._last_now_s

    def send_frame(self) -> None:
        self.emulator.send_sensor_frame(self.sim.sensor_frame())
        self.pty.write(self.emulator.data_to_send())

    def await_command(self, deadline_s: float, now_s: float | None = None) -> bool:
        """Read until the command for the current tick arrives or `deadline_s` (monotonic)."""
        sent_s = time.monotonic()
        tick = self.sim.tick
        while True:
            data = self.pty.read(deadline_s - time.monotonic())
            if data:
                self.emulator.receive_data(data, self._now(now_s))
            command = self.emulator.last_command()
            if command is not None and command.tick == tick:
                self.round_trips_s.append(time.monotonic() - sent_s)
                return True
            if time.monotonic() >= deadline_s:
                self.unanswered += 1
                return False

    def step(self, now_s: float | None = None) -> None:
        targets, flags, _ = self.emulator.effective_targets(self._now(now_s))
        self.sim.apply(targets, flags)
        self.sim.advance()


def codec_unit_s(frames: int = 2000) -> float:
    """One pymavlink encode plus one parse of a sensor frame (s), the median of 5 batches."""
    sim = SimulatedMcu(load_vehicle(), PlantConfig(), seed=2)
    message = sensor_frame_to_message(sim.sensor_frame())
    sender = reefglider_mcu.MAVLink(None, srcSystem=1, srcComponent=158)
    receiver = reefglider_mcu.MAVLink(None, srcSystem=1, srcComponent=1)
    batches = []
    for _ in range(5):
        start = time.process_time()
        for _ in range(frames):
            receiver.parse_buffer(message.pack(sender))
        batches.append((time.process_time() - start) / frames)
    return float(np.median(batches))


def _start(work: Path, profile: Path | None = None,
           options: Sequence[str] = ()) -> tuple[Pty, GroundStation, Daemon, Mcu]:
    pty = Pty.open()
    gcs = GroundStation()
    gcs.start()
    daemon = Daemon(pty, gcs.port, work, profile, options)
    mcu = Mcu(pty)
    deadline = time.monotonic() + START_TIMEOUT_S
    while not gcs.heartbeat.is_set():  # frames at 50 Hz until the daemon is up and talking
        if time.monotonic() > deadline:
            daemon.process.kill()
            raise TimeoutError(f"the daemon did not start:\n{(work / 'daemon.out').read_text()}")
        mcu.send_frame()
        mcu.await_command(time.monotonic() + TICK_S)
        mcu.step()
    return pty, gcs, daemon, mcu


def _ms(values: list[float], fraction: float) -> float:
    return float(np.quantile(np.asarray(values), fraction)) * 1e3


def realtime(minutes: float, work: Path, profile: Path | None,
             options: Sequence[str] = ()) -> None:
    """One real-time run of `minutes`, flown from a ground station, the daemon started with
    `options` besides its link and directories."""
    unit_s = codec_unit_s()
    pty, gcs, daemon, mcu = _start(work, profile, options)
    fly = threading.Thread(target=gcs.fly, daemon=True)
    fly.start()
    mcu.round_trips_s.clear()
    mcu.unanswered = 0
    ticks = round(minutes * 60.0 / TICK_S)
    cpu_start_s, wall_start_s = daemon.cpu_s(), time.monotonic()
    preempted_before = daemon.preemptions()
    next_s = time.monotonic()
    for _ in range(ticks):
        next_s += TICK_S
        mcu.send_frame()
        mcu.await_command(next_s)
        wait_s = next_s - time.monotonic()
        if wait_s > 0:
            time.sleep(wait_s)  # the MCU's 50 Hz schedule (deadline += period)
        mcu.step()
    cpu_s = daemon.cpu_s() - cpu_start_s
    cpu_pct = 100.0 * cpu_s / (time.monotonic() - wall_start_s)
    preempted = daemon.preemptions() - preempted_before
    load_1min = os.getloadavg()[0]
    unit_s = min(unit_s, codec_unit_s())
    fly.join(timeout=5.0)
    depth_m = mcu.sim.state.depth_m
    records = daemon.stop(mcu)
    gcs.stop()
    pty.close()
    run = records[-1]
    pms = [r for r in records if r["type"] == "PM" and r["window_s"] > 5.0] or records[:-1]
    print(f"real time: {minutes:g} min, {ticks} ticks sent, {gcs.messages} messages at the GCS, "
          f"final depth {depth_m:.3f} m, daemon options {' '.join(options) or 'none'}")
    print(f"  daemon: ticks {run['ticks']}, late {run['late_ticks']}, "
          f"missed {run['missed_ticks']}, latency p50 {run['p50_latency_s'] * 1e3:.3f} ms "
          f"p99 {run['p99_latency_s'] * 1e3:.3f} ms max {run['max_latency_s'] * 1e3:.3f} ms")
    print(f"  MCU side round trip: p50 {_ms(mcu.round_trips_s, 0.5):.3f} ms "
          f"p99 {_ms(mcu.round_trips_s, 0.99):.3f} ms max {max(mcu.round_trips_s) * 1e3:.3f} ms, "
          f"unanswered within the tick {mcu.unanswered}")
    print(f"  daemon CPU {cpu_pct:.2f} % of one core, RSS {pms[0]['rss_mb']:.1f} MB first, "
          f"{pms[-1]['rss_mb']:.1f} MB last")
    print(f"  machine: load average {load_1min:.2f} on {os.cpu_count()} cores; the daemon was "
          f"preempted {preempted} times")
    per_tick_s = cpu_s / max(ticks, 1)
    print(f"  yardstick: one pymavlink encode + parse of a sensor frame {unit_s * 1e6:.1f} us "
          f"(this process); daemon CPU per tick {per_tick_s * 1e6:.0f} us = "
          f"{per_tick_s / unit_s:.1f} x; latency p50 {run['p50_latency_s'] / unit_s:.1f} x, "
          f"p99 {run['p99_latency_s'] / unit_s:.1f} x; the 5 % CPU budget (1 ms a tick) is "
          f"{0.001 / unit_s:.1f} x and the 2 ms p99 budget {0.002 / unit_s:.1f} x")
    print(f"  last tick: {daemon.describe_last_tick()}; vehicle said: {gcs.texts[-4:]}")


def lockstep(vehicle_s: float, work: Path) -> None:
    """Lockstep for `vehicle_s` of vehicle time; prints the real-time factor."""
    pty, gcs, daemon, mcu = _start(work)
    fly = threading.Thread(target=gcs.fly, daemon=True)
    fly.start()
    ticks = round(vehicle_s / TICK_S)
    start_tick = mcu.sim.tick
    wall_start_s = time.monotonic()
    for _ in range(ticks):
        vehicle_now_s = (mcu.sim.tick - start_tick) * TICK_S + wall_start_s
        mcu.send_frame()
        if not mcu.await_command(time.monotonic() + 1.0, now_s=vehicle_now_s):
            raise RuntimeError(f"no command for tick {mcu.sim.tick} within 1 s")
        mcu.step(vehicle_now_s)
    wall_s = time.monotonic() - wall_start_s
    fly.join(timeout=5.0)
    daemon.stop(mcu)
    gcs.stop()
    pty.close()
    print(f"lockstep: {ticks} ticks ({vehicle_s:g} s of vehicle time) in {wall_s:.2f} s wall: "
          f"{vehicle_s / wall_s:.1f} x real time (plant + daemon + telemetry); "
          f"round trip p50 {_ms(mcu.round_trips_s, 0.5):.3f} ms")
    print(f"  last tick: {daemon.describe_last_tick()}; vehicle said: {gcs.texts[-4:]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="real-time run length")
    parser.add_argument("--lockstep-s", type=float, default=60.0,
                        help="vehicle seconds of the lockstep run")
    parser.add_argument("--smoke", action="store_true", help="5 s real time, 10 s lockstep")
    parser.add_argument("--profile", type=Path, metavar="FILE",
                        help="run the real-time run's daemon under pyinstrument; its profile "
                             "to FILE")
    parser.add_argument("--realtime", metavar="PRIORITY",
                        help="the real-time run's daemon on SCHED_FIFO at this priority")
    args = parser.parse_args(argv)
    minutes, lockstep_s = (5.0 / 60.0, 10.0) if args.smoke else (args.minutes, args.lockstep_s)
    with tempfile.TemporaryDirectory(prefix="reefglider-bench-") as tmp:
        (Path(tmp) / "rt").mkdir()
        (Path(tmp) / "ls").mkdir()
        realtime(minutes, Path(tmp) / "rt", args.profile,
                 () if args.realtime is None else ("--realtime", args.realtime))
        lockstep(lockstep_s, Path(tmp) / "ls")
    return 0


if __name__ == "__main__":
    sys.exit(main())
