"""The vehicle learns its trim on a perturbed plant (lockstep): the estimate converges to the
plant's true offsets, and a next dive flown from the learned trim starts with its integrators
near zero."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from autopilot.core.autopilot import Autopilot
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle, with_offsets
from sitl.perturb import true_trim_offsets
from sitl.plant import Perturbation, PlantConfig
from tests.closed_loop.harness import Loop

PLANT = Perturbation(mass_pct=4.0, com_x_mm=3.0, com_y_mm=-2.0, offset_bl_mm=2.0,
                     drag_pct=-5.0, added_mass_pct=5.0)
HOLD_DEPTH_M = 0.4
BOOT_S = 5.0


def _dive(loop: Loop, seconds: float) -> None:
    loop.run(BOOT_S)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=HOLD_DEPTH_M).accepted
    loop.run(seconds)


def test_the_estimate_converges_to_the_plants_offsets_and_is_learned_on_disarm() -> None:
    truth = true_trim_offsets(load_vehicle(), PlantConfig(perturbation=PLANT))
    loop = Loop(perturbation=PLANT, params={"TRIM_MIN_TIME": 10.0}, start_depth_m=0.5,
                pistons_mm=(75.0,) * 4)
    _dive(loop, 35.0)
    report = loop.autopilot.trim.report()
    assert report.steady_s > 15.0
    estimate = report.estimate
    assert estimate.net_buoyancy_n == pytest.approx(truth.net_buoyancy_n, rel=0.05)
    np.testing.assert_allclose(estimate.com_offset_mm[:2], truth.com_offset_mm[:2], rtol=0.05)
    assert loop.autopilot.request_arm(False, True).accepted
    learned = loop.autopilot.trim.learned()
    assert learned is not None and learned[0] == estimate


def test_the_next_dive_starts_from_the_learned_trim() -> None:
    """The wrench controller's integrators hold what the model gets wrong: flown with the
    learned trim they stay small (measured: 1.5, 0.15 and 1.5 mm of depth, roll and pitch
    column); without it they have to find 2.5 N and the CoM's 3 and 2 mm (24, 10 and 9.5 mm)."""
    integrators = {}
    errors = {}
    for name, learned in (("file", False), ("learned", True)):
        # The wrench controller's integrators: CTRL_TYPE 2 has none on depth (its observer
        # finds the buoyancy offset), so this compares CTRL_TYPE 1's.
        loop = Loop(perturbation=PLANT, params={"CTRL_TYPE": 1}, start_depth_m=0.5,
                    pistons_mm=(75.0,) * 4)
        if learned:
            offsets = true_trim_offsets(load_vehicle(), PlantConfig(perturbation=PLANT))
            vehicle = with_offsets(load_vehicle(), offsets)
            loop.autopilot = Autopilot(vehicle, loop.params, trim_learned_s=60.0)
        _dive(loop, 25.0)
        rows = loop.records[-500:]
        integrators[name] = [max(abs(getattr(r, f"{axis}_i_mm")) for r in rows)
                             for axis in ("depth", "roll", "pitch")]
        errors[name] = max(abs(r.depth_m - HOLD_DEPTH_M) for r in rows)
    assert errors["learned"] <= errors["file"] + 0.005
    file_depth, file_roll, file_pitch = integrators["file"]
    depth, roll, pitch = integrators["learned"]
    assert file_depth > 5.0 and depth < 0.25 * file_depth
    assert file_pitch > 1.0 and pitch < 0.25 * file_pitch
    assert roll < max(0.25 * file_roll, 0.2)


def test_the_truth_helper_folds_piston_offsets_into_the_three_numbers() -> None:
    model = load_vehicle()
    only_piston = true_trim_offsets(model, PlantConfig(perturbation=Perturbation(
        offset_fl_mm=4.0)))
    area = model.pistons[0].area_m2
    assert only_piston.net_buoyancy_n == pytest.approx(997.0 * 9.80665 * area * 4e-3)
    nothing = true_trim_offsets(model, PlantConfig(perturbation=dataclasses.replace(
        PLANT, mass_pct=0.0, com_x_mm=0.0, com_y_mm=0.0, offset_bl_mm=0.0)))
    assert abs(nothing.net_buoyancy_n) < 1e-9 and max(map(abs, nothing.com_offset_mm)) < 1e-9
