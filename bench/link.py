"""MCU link round trip per tick over a real pseudo-terminal.

One tick: the MCU emulator encodes a sensor frame and writes it to the pty master; the daemon's
McuLink reads the slave (raw mode, as /dev/ttyACM0) until the frame is decoded, answers with a
command and writes it back; the emulator reads it until the command is accepted. The time from
the start of the encode to the accepted command is the round trip. Both ends run in this one
process, in lockstep, so the figure is the link's own cost (two codecs, two pty crossings and the
system calls) without a scheduler hop between processes.

Usage:
    python bench/link.py             # 3000 ticks (60 s of vehicle time)
    python bench/link.py --smoke     # 200 ticks, a few seconds at most; for the test suite
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import time
import tty
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.link_contract import (
    CommandFlags,
    ImuCalibration,
    McuStatus,
    PistonCommand,
    SensorFrame,
)
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.mcu_emulator import McuEmulator

TIMEOUT_S = 2.0
TARGETS_MM = (50.0, 50.0, 50.0, 50.0)


def frame(tick: int) -> SensorFrame:
    """A plausible sensor frame for tick."""
    return SensorFrame(
        tick=tick,
        mcu_time_us=20_000 * tick,
        quat_wxyz=(0.9990482, 0.0, 0.0436194, 0.0),
        rate_body_rad_s=(0.001, -0.002, 0.0005),
        imu_calib=ImuCalibration(3, 3, 3, 2),
        pressure_pa=121_325.0 + tick % 10,
        temperature_c=24.5,
        piston_mm=(50.0, 50.0, 50.0, 50.0),
        battery_v=14.8,
        leak=False,
        status=McuStatus.NONE,
    )


def read_some(fd: int) -> bytes:
    """What fd has to give; waits on select (never sleeps), raises if the pty goes quiet."""
    readable, _, _ = select.select([fd], [], [], TIMEOUT_S)
    if not readable:
        raise TimeoutError("the pty went quiet mid-tick")
    return os.read(fd, 4096)


def run(ticks: int) -> np.ndarray:
    """Round trip of each tick, in microseconds."""
    mcu_fd, host_fd = os.openpty()
    tty.setraw(host_fd)
    link = McuLink(timeout_s=1.0)
    mcu = McuEmulator()
    round_trips_us = np.empty(ticks)
    try:
        for tick in range(ticks):
            start_ns = time.perf_counter_ns()
            now = time.monotonic()
            mcu.send_sensor_frame(frame(tick))
            os.write(mcu_fd, mcu.data_to_send())
            received: SensorFrame | None = None
            while received is None:
                link.receive_data(read_some(host_fd), now)
                for event in link.events_received():
                    if isinstance(event, SensorFrameReceived):
                        received = event.frame
            link.send_command(PistonCommand(received.tick, TARGETS_MM, CommandFlags.ARMED))
            os.write(host_fd, link.data_to_send())
            while (last := mcu.last_command()) is None or last.tick != tick:
                mcu.receive_data(read_some(mcu_fd), now)
            round_trips_us[tick] = (time.perf_counter_ns() - start_ns) / 1000.0
    finally:
        os.close(mcu_fd)
        os.close(host_fd)
    if link.stats.crc_errors or link.stats.frames_lost or mcu.stats.frames_received != ticks:
        raise RuntimeError(f"the link lost data: {link.stats} {mcu.stats}")
    return round_trips_us


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print p50/p99/max of the round trip in microseconds."""
    parser = argparse.ArgumentParser(description="MCU link round trip per tick over a real pty")
    parser.add_argument("--smoke", action="store_true", help="200 ticks: a quick check")
    parser.add_argument("--ticks", type=int, default=3000, help="ticks to run (default 3000)")
    args = parser.parse_args(argv)
    ticks = 200 if args.smoke else args.ticks
    round_trips_us = run(ticks)
    p50, p99 = np.percentile(round_trips_us, [50, 99])
    print(f"link round trip over a pty, {ticks} ticks (sensor frame -> command accepted):")
    print(f"  p50 {p50:.0f} us  p99 {p99:.0f} us  max {round_trips_us.max():.0f} us")
    over_us = 2000.0  # DESIGN.md section 8: p99 <= 2 ms for frame in -> command out
    print(f"  ticks over {over_us / 1000:.0f} ms: {int((round_trips_us > over_us).sum())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
