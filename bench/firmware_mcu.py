"""Lockstep real-time factor with the real firmware as the MCU against the Python emulator.

Each run is `reefglider-sitl --speedup max --arm --mode ALT_HOLD --target-depth 0.5` through the
unchanged daemon, with `--mcu emulator` or `--mcu firmware`, alternating so that both see the
same machine load. The clock starts at the runner's "armed at t=T s" line (the daemon is up, the
link running) and stops at its final line; the real-time factor is the vehicle time between the
two over the wall time between them. The figure is the ratio firmware / emulator, measured in
the same invocation, with the load average.

Usage:
    python bench/firmware_mcu.py                  # 2 runs of each, 60 s of vehicle time each
    python bench/firmware_mcu.py --runs 1 --duration 20
    python bench/firmware_mcu.py --smoke          # one short run of each; for the test suite
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sitl.firmware_mcu import find_or_build_binary  # noqa: E402

ARMED = re.compile(r"armed at t=([\d.]+) s")
END = re.compile(r"sitl: .* at t=([\d.]+) s \(\d+ ticks\)")


def one_run(mcu: str, duration_s: float) -> float:
    """The lockstep real-time factor of one run (vehicle s per wall s, from arming to the end).

    Raises:
        RuntimeError: the run failed or printed neither line.
    """
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as folder:
        process = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--mcu", mcu, "--speedup", "max", "--duration",
             f"{duration_s:g}", "--arm", "--mode", "ALT_HOLD", "--target-depth", "0.5",
             "--gcs", "udpin:127.0.0.1:0"],
            cwd=folder, env=environment, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True)
        assert process.stdout is not None
        start: tuple[float, float] | None = None
        end: tuple[float, float] | None = None
        for line in process.stdout:
            now = time.perf_counter()
            if start is None and (armed := ARMED.search(line)):
                start = (float(armed.group(1)), now)
            elif ended := END.search(line):
                end = (float(ended.group(1)), now)
        status = process.wait()
    if status != 0 or start is None or end is None:
        raise RuntimeError(f"--mcu {mcu}: the run failed (status {status})")
    return (end[0] - start[0]) / (end[1] - start[1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="runs of each MCU (default 2)")
    parser.add_argument("--duration", type=float, default=60.0,
                        help="vehicle seconds per run (default 60)")
    parser.add_argument("--smoke", action="store_true", help="one run of 6 s of each")
    args = parser.parse_args(argv)
    if args.smoke:
        args.runs, args.duration = 1, 6.0
    find_or_build_binary()  # not timed
    factors: dict[str, list[float]] = {"emulator": [], "firmware": []}
    for _ in range(args.runs):
        for mcu in factors:
            factors[mcu].append(one_run(mcu, args.duration))
            print(f"  --mcu {mcu}: {factors[mcu][-1]:.1f}x real time", flush=True)
    emulator = sum(factors["emulator"]) / len(factors["emulator"])
    firmware = sum(factors["firmware"]) / len(factors["firmware"])
    load = os.getloadavg()
    print(f"lockstep real-time factor through the daemon, mean of {args.runs} runs of "
          f"{args.duration:g} s each: emulator {emulator:.1f}x, firmware {firmware:.1f}x; "
          f"firmware / emulator = {firmware / emulator:.2f} "
          f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
