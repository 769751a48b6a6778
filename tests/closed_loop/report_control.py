"""Print docs/control.md's table: the three controllers on the same perturbed plant, same run.

    .venv/bin/python -m tests.closed_loop.report_control

Each controller (CTRL_TYPE 2, the default, with its default quiet hold and with the tight hold
of HOVER_BAND 0, and the baselines 0 and 1) flies the same sequence on the same plant
(harness.PERTURBED, seed 1) in lockstep: boot floating with every piston out, ALT_HOLD to 0.5 m
(from the surface), 0.17 m, 0.58 m, 0.17 m, 60 s each. Settling times are also given as a ratio
to the minimum time of the same rest-to-rest move on the same plant (`reefglider-bound`,
sitl.bound). Then each flies missions/pitch_sawtooth.toml and every climb-rate leg's bottom or
top is compared with the planned depth, with the leg's glide angle and horizontal distance. It
ends with the wall time and the load average.

Figures per move: settling within 3 cm (s), overshoot (cm), depth RMS over the last 30 s of the
segment (mm), largest |roll| or |pitch| from the move's start until settled (deg; from the
surface also from the first tick the vehicle is fully under the water), piston travel
of the four over the last 30 s (mm/min) and the share of those ticks with a piston moving
(sitl.moves defines them; a campaign's table metrics are the same figures over many plants,
docs/campaigns.md).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.core.mission_items import MissionCommand
from autopilot.core.params import ControllerType
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from sitl.bound import HeaveModel, minimum_time
from sitl.plant import Plant, PlantConfig
from tests.closed_loop.harness import PERTURBED, TICK_S, Loop, settling
from tests.closed_loop.mission_loop import (
    DEPTH,
    EAST,
    MISSIONS_DIR,
    NORTH,
    SEQ,
    T,
    fly,
    mission_items,
)

BOOT_S = 5.0
SEGMENT_S = 60.0
TAIL_S = 30.0
SEQUENCE = ((0.5, 0.0), (0.17, 0.5), (0.58, 0.17), (0.17, 0.58))
"""(target, start) of each ALT_HOLD segment, m below the floating zero."""
REPORTED = (0, 2, 3)  # the surface -> 0.5 m, and the paper's step down and back


@dataclass(frozen=True, slots=True)
class Move:
    """One depth change's figures (see the module docstring)."""

    start_m: float
    target_m: float
    settling_s: float
    overshoot_m: float
    rms_m: float
    tilt_deg: float
    submerged_tilt_deg: float
    travel_mm_min: float
    moving_pct: float


def bounds() -> dict[tuple[float, float], float]:
    """The minimum time of each reported move on the perturbed plant (s)."""
    plant = Plant(load_vehicle(), PlantConfig(perturbation=PERTURBED, floor_depth_m=None))
    zero = plant.initial_state(None, (100.0,) * 4).depth_m
    heave = HeaveModel.from_plant(plant)
    out = {}
    for index in REPORTED:
        target, start = SEQUENCE[index]
        start_mm = 100.0 if start == 0.0 else None
        out[(start, target)] = minimum_time(heave, zero + start, zero + target, start_mm).time_s
    return out


@dataclass(frozen=True, slots=True)
class Setting:
    """One column of the table: a controller and the parameters it flies with."""

    label: str
    params: dict[str, float]


SETTINGS = (
    Setting("CASCADE (2), default", {"CTRL_TYPE": ControllerType.CASCADE}),
    Setting("CASCADE (2), tight hold: HOVER_BAND 0",
            {"CTRL_TYPE": ControllerType.CASCADE, "HOVER_BAND": 0.0}),
    Setting("PAPER_MIXER (0)", {"CTRL_TYPE": ControllerType.PAPER_MIXER}),
    Setting("WRENCH (1)", {"CTRL_TYPE": ControllerType.WRENCH}),
)


def alt_hold_moves(params: dict[str, float]) -> list[Move]:
    """Fly the ALT_HOLD sequence with one setting."""
    loop = Loop(params=params)
    loop.run(BOOT_S)
    loop.arm(Mode.ALT_HOLD)
    moves = []
    for index, (target, start) in enumerate(SEQUENCE):
        t0 = BOOT_S + index * SEGMENT_S
        assert loop.autopilot.set_guided_target(depth_m=target).accepted
        loop.run(SEGMENT_S)
        rows = loop.segment(t0, t0 + SEGMENT_S)
        figures = settling(rows, 1, target, start, 0.03, tail_s=TAIL_S)
        moves.append(Move(
            start, target, figures.settling_s, figures.overshoot, figures.rms_error,
            figures.max_tilt_deg, figures.submerged_tilt_deg, figures.travel_mm_per_min,
            100.0 * figures.moving_fraction,
        ))
    return moves


@dataclass(frozen=True, slots=True)
class Leg:
    """One climb-rate leg of a sawtooth: planned and reached end depth (m), glide angle below
    the horizontal (deg) and horizontal distance (m) over the leg."""

    planned_m: float
    reached_m: float
    glide_deg: float
    distance_m: float


def sawtooth_legs(params: dict[str, float]) -> list[Leg]:
    """Fly missions/pitch_sawtooth.toml with one controller and measure every climb-rate leg.

    A leg's end is the extreme depth from the leg's start to the end of the item after it (the
    tilt of the next leg holds the leg's end depth); its planned end is the depth before the
    leg plus its rate times its duration."""
    items = mission_items(MISSIONS_DIR / "pitch_sawtooth.toml")
    loop = fly(items, 400.0, params=params)
    rows: NDArray[np.float64] = loop.rows()
    legs = []
    planned = -items[0].z
    for item in items:
        if item.command != MissionCommand.NAV_ATTITUDE_TIME or item.x == 0:
            continue
        rate = -item.x / 1000.0  # positive down
        start = planned
        planned = start + rate * item.param1
        span = rows[(rows[:, SEQ] >= item.seq) & (rows[:, SEQ] <= item.seq + 1)]
        leg = rows[rows[:, SEQ] == item.seq]
        reached = float(np.max(span[:, DEPTH]) if rate > 0 else np.min(span[:, DEPTH]))
        distance = math.hypot(leg[-1, NORTH] - leg[0, NORTH], leg[-1, EAST] - leg[0, EAST])
        vertical = abs(leg[-1, DEPTH] - leg[0, DEPTH])
        legs.append(Leg(planned, reached, math.degrees(math.atan2(vertical, distance)), distance))
        assert leg[-1, T] > leg[0, T]
    return legs


def main() -> None:
    """Print the table and the sawtooth legs."""
    started = time.perf_counter()
    kinds = tuple(range(len(SETTINGS)))
    limits = bounds()
    moves = {kind: alt_hold_moves(SETTINGS[kind].params) for kind in kinds}
    print(f"plant: {PERTURBED}, seed 1, lockstep {TICK_S * 1000:.0f} ms ticks")
    header = "| figure | " + " | ".join(setting.label for setting in SETTINGS) + " |"
    print(header)
    print("|" + " --- |" * (len(kinds) + 1))
    for index in REPORTED:
        target, start = SEQUENCE[index]
        bound = limits[(start, target)]
        label = "surface" if start == 0.0 else f"{start} m"
        cells = [moves[k][index] for k in kinds]
        print(f"| {label} -> {target} m: settling within 3 cm (bound {bound:.1f} s) | "
              + " | ".join(f"{m.settling_s:.1f} s ({m.settling_s / bound:.2f} x)" for m in cells)
              + " |")
        print(f"| {label} -> {target} m: overshoot | "
              + " | ".join(f"{100 * m.overshoot_m:.1f} cm" for m in cells) + " |")
        print(f"| {label} -> {target} m: largest roll/pitch while moving | "
              + " | ".join(f"{m.tilt_deg:.2f} deg" for m in cells) + " |")
        if start == 0.0:  # from floating: the same once the vehicle is under the water
            print(f"| {label} -> {target} m: largest roll/pitch while moving, submerged | "
                  + " | ".join(f"{m.submerged_tilt_deg:.2f} deg" for m in cells) + " |")
        print(f"| at {target} m: depth RMS, last 30 s | "
              + " | ".join(f"{1000 * m.rms_m:.1f} mm" for m in cells) + " |")
        print(f"| at {target} m: pistons moving / travel, last 30 s | "
              + " | ".join(f"{m.moving_pct:.0f} % / {m.travel_mm_min:.0f} mm/min" for m in cells)
              + " |")
    print()
    print("| pitch sawtooth leg | " + " | ".join(
        f"{setting.label}: end vs plan, glide, distance" for setting in SETTINGS) + " |")
    print("|" + " --- |" * (len(kinds) + 1))
    legs = {kind: sawtooth_legs(SETTINGS[kind].params) for kind in kinds}
    for index, first in enumerate(legs[kinds[0]]):
        print(f"| {index + 1}: to {first.planned_m:.2f} m | " + " | ".join(
            f"{100 * (leg.reached_m - leg.planned_m):+.1f} cm, {leg.glide_deg:.0f} deg, "
            f"{leg.distance_m:.2f} m" for leg in (legs[k][index] for k in kinds)) + " |")
    print()
    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    print(f"{time.perf_counter() - started:.0f} s wall, load average {load}")


if __name__ == "__main__":
    main()
