"""The glide table of docs/navigation.md: horizontal speed the SITL plant gives per tilt and rate.

For each axis (x: pitch, y: roll), tilt and vertical rate, the core holds the vehicle level at
1 m in GUIDED, tilts it (low side forward or right), waits 25 s, then descends 3 m with
DEPTH_SPEED_MAX = the rate; the horizontal distance over the descent against the depth change
and the time gives the glide ratio and the mean horizontal speed (the start and stop of the
descent included, as a yo's half-cycle has them). The plant is the perturbed one of the
closed-loop tests. About 6 minutes on an idle core.

    python bench/glide_table.py
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.core.state import Mode
from tests.closed_loop.harness import Loop

TILTS_DEG = (5.0, 10.0, 15.0)
RATES_M_S = (0.03, 0.05)
DESCENT_M = 3.0


def glide(axis: str, tilt_deg: float, rate_m_s: float) -> tuple[float, float, float]:
    """(horizontal m, vertical m, s) of one descent."""
    loop = Loop(params={"DEPTH_SPEED_MAX": rate_m_s, "ANGLE_MAX": 30.0})
    loop.run(5.0)
    loop.arm(Mode.GUIDED)
    loop.autopilot.set_guided_target(depth_m=1.0, roll_rad=0.0, pitch_rad=0.0)
    loop.run(60.0)
    tilt = math.radians(tilt_deg)
    loop.autopilot.set_guided_target(depth_m=1.0, roll_rad=tilt if axis == "y" else 0.0,
                                     pitch_rad=-tilt if axis == "x" else 0.0)
    loop.run(25.0)
    start = loop.mcu.state
    loop.autopilot.set_guided_target(depth_m=1.0 + DESCENT_M)
    loop.run(DESCENT_M / rate_m_s)
    end = loop.mcu.state
    horizontal = math.hypot(end.eta[0] - start.eta[0], end.eta[1] - start.eta[1])
    return horizontal, end.eta[2] - start.eta[2], end.t_s - start.t_s


def main() -> None:
    """Print the table (markdown) and the load average."""
    wall = time.monotonic()
    print("| axis | tilt deg | rate m/s | glide ratio | horizontal speed cm/s |")
    print("|---|---|---|---|---|")
    for axis in ("x", "y"):
        for tilt in TILTS_DEG:
            for rate in RATES_M_S:
                horizontal, vertical, seconds = glide(axis, tilt, rate)
                print(f"| {axis} | {tilt:g} | {rate:g} | {horizontal / vertical:.2f} | "
                      f"{100.0 * horizontal / seconds:.2f} |", flush=True)
    print(f"{time.monotonic() - wall:.0f} s, load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
