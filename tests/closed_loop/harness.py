"""Core and plant in lockstep, no bytes: the SimulatedMcu's frame -> Autopilot.tick -> apply.

`Loop.run(seconds)` advances both by whole 20 ms ticks and records the truth and the command
of every tick, from which `settling` works out the figures the closing note reports (sitl.moves
defines them, for the campaigns' table metrics too).

Depth here is what the autopilot's depth sensor means: depth below where the pressure sensor
was at boot (ArduSub zeroes it the same way). The SITL vehicle boots floating at rest, its body
origin `boot_depth_m` under water, so the plant's true depth relative to boot is compared with
the targets.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from sitl.moves import MoveFigures, move_figures
from sitl.plant import Perturbation, PlantConfig
from sitl.simulated_mcu import SimulatedMcu

TICK_S = SimulatedMcu.TICK_S
PERTURBED = Perturbation(mass_pct=5.0, drag_pct=-5.0, added_mass_pct=5.0)
"""The plant against the model: 5 % heavier (neutral moves from 50 to 81 mm), 5 % less drag,
5 % more added mass."""
PAPER_STEP_BOUND_S = 9.98
"""The minimum time of the paper's step (0.17 m -> 0.58 m, rest to rest, either way within
0.03 s) on PERTURBED: `reefglider-bound --from 0.17 --to 0.58 --mass-pct 5 --drag-pct -5
--added-mass-pct 5`; tests/sim/test_bound.py checks it."""
SURFACE_MOVE_BOUND_S = 14.54
"""The minimum time from floating with every piston out to rest at 0.5 m on PERTURBED:
`reefglider-bound --from 0 --to 0.5 --mass-pct 5 --drag-pct -5 --added-mass-pct 5`."""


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
                               math.degrees(state.eta[3]), math.degrees(state.eta[4]), travel,
                               float(self.mcu.plant.fully_submerged(state))))

    def arm(self, mode: Mode) -> None:
        """Arm and enter `mode`; both must be accepted."""
        decision = self.autopilot.request_arm(True, False)
        assert decision.accepted, decision.reason
        decision = self.autopilot.request_mode(mode)
        assert decision.accepted, decision.reason

    def truth_array(self) -> NDArray[np.float64]:
        """Columns: t_s, depth below boot (m), roll (deg), pitch (deg), total travel (mm), 1 when
        fully submerged (else 0)."""
        return np.array(self.truth)

    def segment(self, t0_s: float, t1_s: float) -> NDArray[np.float64]:
        """The truth rows with t0_s <= t < t1_s."""
        truth = self.truth_array()
        return truth[(truth[:, 0] >= t0_s) & (truth[:, 0] < t1_s)]


def settling(
    rows: NDArray[np.float64], column: int, target: float, start: float, band: float,
    tail_s: float,
) -> MoveFigures:
    """The figures of one set-point segment (sitl.moves, which defines them) for one column of
    `rows` (from `Loop.segment`) against `target`.

    Args:
        rows: truth rows of the segment.
        column: 1 depth, 2 roll, 3 pitch.
        target: the set point.
        start: the value before the step (gives the step's direction).
        band: the settling band (+-).
        tail_s: length of the steady-state window at the segment's end, s.
    """
    return move_figures(rows[:, 0], rows[:, column], target, start, band, tail_s,
                        travel_mm=rows[:, 4], tilt_deg=np.max(np.abs(rows[:, 2:4]), axis=1),
                        submerged=rows[:, 5])
