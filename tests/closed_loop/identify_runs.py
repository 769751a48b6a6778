"""Designed dives on perturbed SITL plants for `reefglider-gcs identify`, and the plants' true
values, shared by tests/closed_loop/test_identify.py and report_identify.py.

The excitation (lockstep, 45 s of vehicle time): boot 5 s submerged at rest, the pistons at the
plant's own neutral; ALT_HOLD with a fast depth profile (DEPTH_SPEED_MAX 0.15 m/s,
DEPTH_ACCEL_MAX 0.03 m/s^2) to 0.7 m and back to 0.4 m, 10 s each, which overshoots and swings
the pistons at full speed both ways (the heave inertia, drag and piston speed); then the default
profile to 0.5 m and a hold for 15 s (the trim at rest).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from autopilot.core.reporting import TickRecord
from autopilot.core.state import Mode
from autopilot.model.hydrostatics import FRESH_WATER_KG_M3, GRAVITY_M_S2
from autopilot.model.vehicle import load_vehicle
from gcs_scripts.ticklog import TickLog
from sitl.perturb import parse, plant_config, true_trim_offsets
from sitl.plant import Plant, PlantConfig
from tests.closed_loop.harness import Loop

PLANTS: tuple[str, ...] = (
    "mass=5,drag=-10,added_mass=8,piston_rate=-10",
    "mass=-3,com_y_mm=2,drag=10,added_mass=-8",
    "mass=2,com_x_mm=3,cob_y_mm=-1.5,offset_fl_mm=3,offset_br_mm=-2,piston_rate=10",
    "mass=-4,com_x_mm=-2.5,com_y_mm=-1.5,drag=-15,added_mass=10",
)
"""The perturbations (`--perturb` syntax) the identify test recovers."""
DRAG_AT_M_S = 0.05
"""Heave drag is compared at this vertical speed (m/s)."""
QUANTITIES = ("net buoyancy (N)", "CoM offset x (mm)", "CoM offset y (mm)",
              "heave inertia (kg)", f"heave drag at {DRAG_AT_M_S:g} m/s (N)",
              "piston speed (mm/s)")


@dataclass(frozen=True, slots=True)
class Values:
    """One value per `QUANTITIES` entry."""

    values: tuple[float, float, float, float, float, float]


def true_values(config: PlantConfig) -> Values:
    """The plant's: trim offsets folded as `true_trim_offsets`, its heave inertia (rigid body
    and added mass), its heave drag at DRAG_AT_M_S (linear damping, quadratic damping and the
    plate's broadside drag) and its actuators' no-load speed."""
    model = load_vehicle()
    plant = Plant(model, config)
    offsets = true_trim_offsets(model, config)
    coefficients = plant.coefficients
    quadratic = (coefficients.quadratic_damping[2]
                 + coefficients.plate.half_area_rho * coefficients.plate.cd_normal)
    w = DRAG_AT_M_S
    drag = float(plant.linear_damping[2] * w + quadratic * w * w)
    return Values((offsets.net_buoyancy_n, offsets.com_offset_mm[0], offsets.com_offset_mm[1],
                   float(plant.mass_matrix[2, 2]), drag,
                   plant.model.actuator.speed_no_load_mm_s))


def fly(spec: str) -> TickLog:
    """The designed dive on the plant `spec` as a tick log (`gcs_scripts.ticklog.TickLog`)."""
    data = np.array(fly_rows(spec), dtype=np.float64)
    return TickLog(TickRecord.columns(), data, 0)


@functools.cache
def fly_rows(spec: str) -> tuple[tuple[float | int, ...], ...]:
    """The designed dive on the plant `spec`: its tick records' rows (cached: the tests and
    the report share runs)."""
    config = plant_config(parse(spec))
    model = load_vehicle()
    offsets = true_trim_offsets(model, config)
    per_mm = 4 * FRESH_WATER_KG_M3 * GRAVITY_M_S2 * model.pistons[0].area_m2 * 1e-3
    neutral = 50.0 - offsets.net_buoyancy_n / per_mm
    # Flown by the wrench PIDs (CTRL_TYPE 1) with their set-point profile opened up: the fit
    # needs the pistons at full speed for a while, which a PID's saturated step gives, and
    # CTRL_TYPE 2, planning within HV_MARGIN of the piston speed, never does below the surface.
    loop = Loop(perturbation=config.perturbation, start_depth_m=0.45,
                pistons_mm=(neutral,) * 4,
                params={"CTRL_TYPE": 1, "DEPTH_SPEED_MAX": 0.15, "DEPTH_ACCEL_MAX": 0.03})
    loop.run(5.0)
    loop.arm(Mode.ALT_HOLD)
    for depth_m in (0.7, 0.4):
        assert loop.autopilot.set_guided_target(depth_m=depth_m).accepted
        loop.run(10.0)
    loop.params.set("DEPTH_SPEED_MAX", 0.05)
    loop.params.set("DEPTH_ACCEL_MAX", 0.005)
    assert loop.autopilot.set_guided_target(depth_m=0.5).accepted
    loop.run(15.0)
    return tuple(record.row() for record in loop.records)
