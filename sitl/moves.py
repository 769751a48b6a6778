"""One set-point change's figures, as docs/control.md's controller table defines them.

The closed-loop report (tests/closed_loop/report_control.py, through harness.settling) and the
campaigns' table metrics (sitl.campaign.metrics) both compute them here, from per-tick arrays of
one move: from the tick the new target took effect to the move's end (the next target, or the
end of the run).

- settling_s: from the move's first tick until the error stays within the band for good (inf
  when the last tick is outside it; 0 when no tick ever was).
- overshoot: the largest excursion past the target, in the direction of the move (>= 0).
- rms_error, max_abs_error: over the move's last `tail_s` (the hold).
- travel_mm_per_min: the pistons' travel (all four) per minute over the last `tail_s`.
- moving_fraction: the share of the last `tail_s`'s ticks in which a piston moved.
- max_tilt_deg: the largest |roll| or |pitch| from the move's first tick until settled (over
  the whole move when it never settles).
- submerged_tilt_deg: the same from the first tick the vehicle is fully under the water
  (`sitl.plant.Plant.fully_submerged`), so without the attitude it floats at before it leaves the
  surface: the whole of max_tilt_deg for a move that starts submerged; NaN when it was not
  submerged before it settled, or nobody said when it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MOVING_MM = 1e-9
"""Travel within one tick above which a piston counts as moving (mm)."""


@dataclass(frozen=True, slots=True)
class MoveFigures:
    """Figures of one move (the module docstring defines each)."""

    settling_s: float
    overshoot: float
    rms_error: float
    max_abs_error: float
    travel_mm_per_min: float
    moving_fraction: float
    max_tilt_deg: float
    submerged_tilt_deg: float


def move_figures(t: FloatArray, value: FloatArray, target: float, start: float, band: float,
                 tail_s: float, travel_mm: FloatArray, tilt_deg: FloatArray,
                 submerged: FloatArray | None = None) -> MoveFigures:
    """The figures of one move.

    Args:
        t: vehicle time of each tick of the move (s), at least one tick.
        value: the channel (depth m, or an angle) at each tick.
        target: the set point.
        start: the value before the move (gives its direction).
        band: the settling band (+-, the channel's unit).
        tail_s: the hold's window at the move's end (s).
        travel_mm: the pistons' total travel so far at each tick (mm).
        tilt_deg: max(|roll|, |pitch|) at each tick (deg).
        submerged: 1 at each tick the vehicle is fully under the water, else 0 (None: unknown).
    """
    error = value - target
    outside = np.nonzero(np.abs(error) > band)[0]
    if not len(outside):
        settled_index = 0
    elif outside[-1] + 1 < len(t):
        settled_index = int(outside[-1]) + 1
    else:
        settled_index = len(t)
    settling_s = math.inf if settled_index == len(t) else float(t[settled_index] - t[0])
    direction = math.copysign(1.0, target - start)
    tail = t >= t[-1] - tail_s
    tail_t = t[tail]
    minutes = (tail_t[-1] - tail_t[0]) / 60.0
    tail_travel = travel_mm[tail]
    steps = np.diff(tail_travel)
    until = t <= t[0] + settling_s
    moving = tilt_deg[until]
    submerged_tilt = math.nan
    if submerged is not None and np.any(submerged > 0.5):
        under = until & (np.arange(len(t)) >= int(np.argmax(submerged > 0.5)))
        submerged_tilt = float(np.max(tilt_deg[under])) if np.any(under) else math.nan
    return MoveFigures(
        settling_s=settling_s,
        overshoot=float(max(0.0, np.max(direction * error))),
        rms_error=float(np.sqrt(np.mean(error[tail] ** 2))),
        max_abs_error=float(np.max(np.abs(error[tail]))),
        travel_mm_per_min=(float((tail_travel[-1] - tail_travel[0]) / minutes) if minutes > 0
                           else 0.0),
        moving_fraction=float(np.mean(steps > MOVING_MM)) if len(steps) else 0.0,
        max_tilt_deg=float(np.max(moving)) if len(moving) else 0.0,
        submerged_tilt_deg=submerged_tilt,
    )
