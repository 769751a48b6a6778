"""Talk to the vehicle's Teensy directly, with the daemon stopped: sensors, pistons, calibration.

docs/vehicle-setup.md uses it for the first power-up and to calibrate the potentiometers. It
speaks the MCU link as the daemon does (autopilot.protocol.mcu_link): each sensor frame is
answered with a command holding the pistons at --pistons, so the firmware's watchdog stays quiet.

    python scripts/mcu_bench.py --serial /dev/reefglider-mcu               # watch, pistons out
    python scripts/mcu_bench.py --serial auto --pistons 0,0,0,0 --seconds 30
    python scripts/mcu_bench.py --serial auto --calibrate                   # the pot procedure

Without --pistons the tool sends nothing and the firmware's watchdog holds every piston at 100 mm
(which is also the calibration's first end). The potentiometer counts are computed back from the
millimetres the firmware reports, through the calibration in firmware/core/board_config.hpp
(the values it was flashed with).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import serial  # noqa: E402

from autopilot.link_contract import CommandFlags, PistonCommand, SensorFrame  # noqa: E402
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived  # noqa: E402
from autopilot.runtime.teensy_port import PortNotFound, find_teensy_port  # noqa: E402

BOARD_CONFIG = ROOT / "firmware" / "core" / "board_config.hpp"
NAMES = ("FL", "BL", "BR", "FR")
SETTLE_S = 25.0  # a full stroke takes about 21 s unloaded


def flashed_calibration(text: str) -> list[tuple[int, int]]:
    """The (counts at 0 mm, counts at 100 mm) of the four pots in board_config.hpp's text."""
    found = re.findall(r"\{\s*(?:true|false)\s*,\s*(\d+)\s*,\s*(\d+)\s*\}", text)
    if len(found) != 4:
        raise ValueError("board_config.hpp: expected four PotCalibration entries")
    return [(int(a), int(b)) for a, b in found]


def counts_from_mm(mm: float, calibration: tuple[int, int]) -> float:
    """The ADC counts behind a reported stroke, through the flashed calibration."""
    low, high = calibration
    return low + mm * (high - low) / 100.0


def calibration_lines(at_0_mm: Sequence[float], at_100_mm: Sequence[float]) -> str:
    """The PotCalibration initialiser for board_config.hpp from the counts measured at both
    ends (a NaN end: that pot is not wired)."""
    entries = []
    for low, high in zip(at_0_mm, at_100_mm, strict=True):
        if math.isnan(low) or math.isnan(high) or abs(high - low) < 100:
            entries.append("{false, 0, 1023}")
        else:
            entries.append(f"{{true, {round(low)}, {round(high)}}}")
    return "  PotCalibration pot[4] = {" + ", ".join(entries) + "};"


class Bench:
    """The serial port and the daemon's end of the link."""

    def __init__(self, device: str, pistons: tuple[float, float, float, float] | None) -> None:
        self.port = serial.Serial(device, 115200, timeout=0.05)
        self.link = McuLink(timeout_s=1.0)
        self.pistons = pistons
        self.last: SensorFrame | None = None

    def run_for(self, seconds: float, show: bool) -> None:
        end = time.monotonic() + seconds
        shown = 0.0
        while time.monotonic() < end:
            now = time.monotonic()
            self.link.receive_data(self.port.read(4096), now)
            for event in self.link.events_received():
                if isinstance(event, SensorFrameReceived):
                    self.last = event.frame
                    if self.pistons is not None:
                        self.link.send_command(PistonCommand(event.frame.tick, self.pistons,
                                                             CommandFlags.ARMED))
            self.port.write(self.link.data_to_send())
            if show and self.last is not None and now - shown >= 0.5:
                shown = now
                print(describe(self.last, self.link), flush=True)


def describe(frame: SensorFrame, link: McuLink) -> str:
    """One line of what a frame says."""
    q = frame.quat_wxyz
    c = frame.imu_calib
    pistons = " ".join(f"{n} {mm:6.2f}" for n, mm in zip(NAMES, frame.piston_mm, strict=True))
    stats = link.stats
    return (f"tick {frame.tick} status {int(frame.status):#06b} | q {q[0]:+.3f} {q[1]:+.3f} "
            f"{q[2]:+.3f} {q[3]:+.3f} calib sys {c.system} gyro {c.gyro} accel {c.accel} mag "
            f"{c.mag} | {frame.pressure_pa:9.0f} Pa {frame.temperature_c:5.2f} C | {pistons} mm "
            f"| {frame.battery_v:5.2f} V leak {int(frame.leak)} | crc {stats.crc_errors} "
            f"lost {stats.frames_lost}")


def _pistons(text: str) -> tuple[float, float, float, float]:
    values = [float(v) for v in text.split(",")]
    if len(values) != 4 or not all(0.0 <= v <= 100.0 for v in values):
        raise argparse.ArgumentTypeError("four targets FL,BL,BR,FR within 0..100 mm")
    return values[0], values[1], values[2], values[3]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--serial", required=True, help="the Teensy's port, or auto")
    parser.add_argument("--pistons", type=_pistons, metavar="FL,BL,BR,FR",
                        help="hold the pistons here (mm); default: send nothing (watchdog: 100)")
    parser.add_argument("--seconds", type=float, default=float("inf"), help="then exit")
    parser.add_argument("--calibrate", action="store_true",
                        help="drive every piston to 100 then 0 mm and print the new "
                             "PotCalibration line for board_config.hpp")
    args = parser.parse_args(argv)
    device = args.serial
    if device == "auto":
        try:
            device = find_teensy_port()
        except PortNotFound as err:
            parser.error(str(err))
    if not args.calibrate:
        Bench(device, args.pistons).run_for(args.seconds, show=True)
        return 0
    flashed = flashed_calibration(BOARD_CONFIG.read_text(encoding="utf-8"))
    ends = []
    for target in (100.0, 0.0):
        bench = Bench(device, (target,) * 4)
        print(f"driving every piston to {target:g} mm for {SETTLE_S:g} s ...", flush=True)
        bench.run_for(SETTLE_S, show=False)
        if bench.last is None:
            print("no sensor frame from the MCU", file=sys.stderr)
            return 1
        ends.append([counts_from_mm(mm, cal)
                     for mm, cal in zip(bench.last.piston_mm, flashed, strict=True)])
        bench.port.close()
    print("put this in firmware/core/board_config.hpp and flash again:")
    print(calibration_lines(ends[1], ends[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
