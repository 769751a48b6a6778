"""The pistons' speed shared between depth and attitude (autopilot.core.rate_allocation)."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.core.rate_allocation import LEAD_MM, PistonSpeed, piston_speed, shared_command
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from tests.core.fakes import Rig

DEPTH = np.array([-1.0, -1.0, -1.0, -1.0])
PITCH = np.array([1.0, -1.0, -1.0, 1.0])
LOWER = np.zeros(4)
UPPER = np.full(4, 100.0)
SPEED = PistonSpeed(4.0, 5.0)
DT = 0.02


def command(previous: np.ndarray, wanted: np.ndarray, share: float = 0.1,
            known: np.ndarray | None = None) -> np.ndarray:
    return shared_command(previous, previous if known is None else known, wanted, DEPTH, SPEED,
                          share, DT, LOWER, UPPER)


def test_a_depth_move_alone_runs_at_the_slower_speed_of_the_direction() -> None:
    start = np.full(4, 50.0)
    retract = command(start, start + 20.0 * DEPTH)  # positive column: retract
    assert retract == pytest.approx(start - 5.0 * DT)
    extend = command(start, start - 20.0 * DEPTH)
    assert extend == pytest.approx(start + 4.0 * DT)


def test_while_the_depth_fits_in_a_tick_the_strokes_go_out_as_they_are() -> None:
    start = np.full(4, 50.0)
    wanted = start + 0.05 * DEPTH + 2.0 * PITCH
    assert command(start, wanted) == pytest.approx(wanted)


def test_the_attitude_keeps_its_share_while_the_depth_wants_all_the_speed() -> None:
    start = np.full(4, 50.0)
    wanted = start + 20.0 * DEPTH + 2.0 * PITCH
    moved = command(start, wanted, share=0.25) - start
    differential = float(PITCH @ moved) / 4.0
    assert differential == pytest.approx(0.25 * 4.0 * DT)  # a quarter of the slower speed
    assert np.all(np.abs(moved) <= 5.0 * DT + 1e-12)
    assert np.all(moved <= 4.0 * DT + 1e-12)
    assert float(DEPTH @ moved) / 4.0 > 0.0  # the depth still moves, with what is left


def test_with_no_share_the_depth_goes_first() -> None:
    start = np.full(4, 50.0)
    wanted = start + 0.1 * DEPTH + 2.0 * PITCH  # the depth wants the whole tick's retraction
    moved = command(start, wanted, share=0.0) - start
    assert moved == pytest.approx(0.1 * DEPTH)
    assert float(PITCH @ moved) == pytest.approx(0.0, abs=1e-12)


def test_sensor_noise_in_the_attitude_takes_little_of_the_depth_speed() -> None:
    start = np.full(4, 50.0)
    moved = command(start, start + 20.0 * DEPTH + 0.01 * PITCH, share=0.5) - start
    assert float(DEPTH @ moved) / 4.0 > 0.9 * 4.0 * DT


def test_the_command_never_leads_a_piston_by_more_than_the_lead() -> None:
    known = np.full(4, 50.0)
    previous = known + 3.0  # a piston slower than the model, or a quiet hold's step
    out = command(previous, known + 30.0, known=known)
    assert np.all(out <= known + LEAD_MM + 5.0 * DT + 1e-12)


def test_the_command_stays_within_the_stroke() -> None:
    start = np.array([0.01, 0.01, 99.99, 99.99])
    out = command(start, np.array([-5.0, -5.0, 105.0, 105.0]))
    assert np.all(out >= LOWER) and np.all(out <= UPPER)


def test_no_time_keeps_the_previous_command() -> None:
    start = np.full(4, 50.0)
    out = shared_command(start, start, start + 10.0, DEPTH, SPEED, 0.1, 0.0, LOWER, UPPER)
    assert out == pytest.approx(start)


def test_the_pistons_speed_falls_with_the_load_only_extending() -> None:
    vehicle = load_vehicle()
    shallow, deep = piston_speed(vehicle, 997.0, 0.0), piston_speed(vehicle, 997.0, 20.0)
    assert deep.extend_mm_s < shallow.extend_mm_s
    assert deep.retract_mm_s == shallow.retract_mm_s == vehicle.actuator.speed_no_load_mm_s


def _pitch_integrator_after(ctrl_type: int, follow: bool) -> tuple[float, float]:
    """A submerged vehicle held 1.1 degree nose-up for 4 s in ALT_HOLD (HOVER_BAND 0: in
    control all the time): the pitch integrator before and after, with pistons that follow the
    command or stay where they were."""
    rig = Rig()
    rig.params.set("CTRL_TYPE", ctrl_type)
    rig.params.set("HOVER_BAND", 0.0)
    rig.armed_in(Mode.ALT_HOLD, depth_m=1.0)
    pistons = (50.0, 50.0, 50.0, 50.0)
    before = rig.run(0.02, pitch_rad=0.02, piston_mm=pistons).record.pitch_i_mm
    for _ in range(200):
        result = rig.run(0.02, pitch_rad=0.02, piston_mm=pistons)
        if follow:
            pistons = tuple(float(v) for v in result.command.target_mm)  # type: ignore[assignment]
    return before, result.record.pitch_i_mm


def test_under_water_the_attitude_integrators_wait_for_the_pistons() -> None:
    before, after = _pitch_integrator_after(2, follow=False)
    assert abs(after - before) < 0.05, "no growth towards a moment not yet delivered"
    before, after = _pitch_integrator_after(2, follow=True)
    assert abs(after - before) > 0.5, "pistons that follow: the integrator does its work"
    before, after = _pitch_integrator_after(1, follow=False)
    assert abs(after - before) > 0.5, "the baselines are unchanged"
