"""Core and plant in lockstep, no bytes: the SimulatedMcu's frame -> Autopilot.tick -> apply.

`Loop.run(seconds)` advances both by whole 20 ms ticks and records the truth and the command
of every tick, from which `settling` works out the figures the closing note reports.

Depth here is what the autopilot's depth sensor means: depth below where the pressure sensor
was at boot (ArduSub zeroes it the same way). The SITL vehicle boots floating at rest, its body
origin `boot_depth_m` under water, so the plant's true depth relative to boot is compared with
the targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from sitl.plant import Perturbation, PlantConfig
from sitl.simulated_mcu import SimulatedMcu

TICK_S = SimulatedMcu.TICK_S
PERTURBED = Perturbation(mass_pct=5.0, drag_pct=-5.0, added_mass_pct=5.0)
"""The plant against the model: 5 % heavier (neutral moves from 50 to 81 mm), 5 % less drag,
5 % more added mass."""


@dataclass(frozen=True, slots=True)
class Settling:
    """Figures of one set-point segment.

    Attributes:
        settling_s: time from the segment's start until the error stays within the band, s.
        overshoot: largest excursion past the target, in the step's direction (>= 0).
        rms_error: RMS error over the segment's last `tail_s`.
        max_abs_error: largest |error| over the last `tail_s`.
        travel_mm_per_min: piston travel (all four) per minute over the last `tail_s`.
    """

    settling_s: float
    overshoot: float
    rms_error: float
    max_abs_error: float
    travel_mm_per_min: float


class Loop:
    """An Autopilot flying a SimulatedMcu, one tick at a time."""

    def __init__(
        self,
        perturbation: Perturbation = PERTURBED,
        params: dict[str, float] | None = None,
        seed: int = 1,
        start_depth_m: float | None = None,
        pistons_mm: tuple[float, float, float, float] = (100.0, 100.0, 100.0, 100.0),
    ) -> None:
        model = load_vehicle()
        self.params = ParamStore(default_param_specs())
        # The rig boots its vehicle at rest, often under water, and arms it later; a disarmed
        # vehicle floats (DISARM_FLOAT 1, docs/safety.md), which would move it before the test
        # begins, so the rig's vehicle holds its pistons until armed unless a test says else.
        self.params.set("DISARM_FLOAT", 0)
        for name, value in (params or {}).items():
            self.params.set(name, value)
        self.mcu = SimulatedMcu(
            model, PlantConfig(perturbation=perturbation, floor_depth_m=None), seed=seed,
            start_depth_m=start_depth_m, pistons_mm=pistons_mm,
        )
        self.autopilot = Autopilot(model, self.params)
        self.boot_depth_m = self.mcu.state.depth_m
        self.records: list[TickRecord] = []
        self.truth: list[tuple[float, ...]] = []

    def run(self, seconds: float) -> None:
        """Advance core and plant by `seconds` (whole ticks)."""
        for _ in range(round(seconds / TICK_S)):
            result = self.autopilot.tick(self.mcu.sensor_frame())
            self.mcu.apply(result.command.target_mm, result.command.flags)
            self.mcu.advance()
            state = self.mcu.state
            travel = sum(p.travel_mm for p in state.pistons)
            self.records.append(result.record)
            self.truth.append((state.t_s, state.depth_m - self.boot_depth_m,
                               math.degrees(state.eta[3]), math.degrees(state.eta[4]), travel))

    def arm(self, mode: Mode) -> None:
        """Arm and enter `mode`; both must be accepted."""
        decision = self.autopilot.request_arm(True, False)
        assert decision.accepted, decision.reason
        decision = self.autopilot.request_mode(mode)
        assert decision.accepted, decision.reason

    def truth_array(self) -> NDArray[np.float64]:
        """Columns: t_s, depth below boot (m), roll (deg), pitch (deg), total travel (mm)."""
        return np.array(self.truth)

    def segment(self, t0_s: float, t1_s: float) -> NDArray[np.float64]:
        """The truth rows with t0_s <= t < t1_s."""
        truth = self.truth_array()
        return truth[(truth[:, 0] >= t0_s) & (truth[:, 0] < t1_s)]


def settling(
    rows: NDArray[np.float64], column: int, target: float, start: float, band: float,
    tail_s: float,
) -> Settling:
    """Settling figures of one column of `rows` (from `Loop.segment`) against `target`.

    Args:
        rows: truth rows of the segment.
        column: 1 depth, 2 roll, 3 pitch.
        target: the set point.
        start: the value before the step (gives the step's direction).
        band: the settling band (+-).
        tail_s: length of the steady-state window at the segment's end, s.
    """
    t = rows[:, 0]
    error = rows[:, column] - target
    outside = np.nonzero(np.abs(error) > band)[0]
    settled_at = t[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(t) else t[0]
    if len(outside) and outside[-1] + 1 >= len(t):
        settled_at = math.inf
    direction = math.copysign(1.0, target - start)
    tail = t >= t[-1] - tail_s
    minutes = (t[tail][-1] - t[tail][0]) / 60.0
    return Settling(
        settling_s=float(settled_at - t[0]),
        overshoot=float(max(0.0, np.max(direction * error))),
        rms_error=float(np.sqrt(np.mean(error[tail] ** 2))),
        max_abs_error=float(np.max(np.abs(error[tail]))),
        travel_mm_per_min=float((rows[tail][-1, 4] - rows[tail][0, 4]) / minutes),
    )
