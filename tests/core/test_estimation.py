"""Estimation: depth from pressure and density, the tracker, validity, surface capture, pistons."""

from __future__ import annotations

import math

import numpy as np

from autopilot.core.estimation import (
    EstimatorConfig,
    EstimatorState,
    depth_from_pressure_m,
    end_surface_fit,
    estimate_step,
    recapture_surface,
)
from autopilot.link_contract import McuStatus
from autopilot.model.frames import quaternion_to_euler
from tests.core.fakes import RHO, SURFACE_PA, frame, quat_from_euler

CONFIG = EstimatorConfig(rho_kg_m3=RHO, vz_time_constant_s=0.7, depth_rate_limit_m_s=2.0,
                         depth_timeout_s=1.0, piston_speed_mm_s=4.8)
G = 9.80665


def _run(depths_m: list[float], state: EstimatorState | None = None) -> EstimatorState:
    state = state or EstimatorState()
    start = 0 if state.estimate is None else round(state.estimate.t_s / 0.02) + 1
    for k, depth in enumerate(depths_m):
        state = estimate_step(CONFIG, state, frame(start + k, depth_m=depth), None, False)
    return state


def test_depth_uses_the_density() -> None:
    np.testing.assert_allclose(depth_from_pressure_m(SURFACE_PA + 9780.0, SURFACE_PA, 997.0),
                               9780.0 / (997.0 * G))
    fresh = depth_from_pressure_m(SURFACE_PA + 1e4, SURFACE_PA, 997.0)
    salt = depth_from_pressure_m(SURFACE_PA + 1e4, SURFACE_PA, 1025.0)
    np.testing.assert_allclose(fresh / salt, 1025.0 / 997.0)


def test_surface_pressure_captured_from_the_first_valid_frame() -> None:
    state = estimate_step(CONFIG, EstimatorState(), frame(0, pressure_pa=math.nan,
                                                        status=McuStatus.BARO_FAULT), None, False)
    assert math.isnan(state.surface_pressure_pa)
    state = estimate_step(CONFIG, state, frame(1, depth_m=0.3), None, False)
    np.testing.assert_allclose(state.surface_pressure_pa, SURFACE_PA + RHO * G * 0.3)
    assert state.estimate is not None and state.estimate.depth_m == 0.0


def test_surface_pressure_is_fitted_over_the_first_half_second() -> None:
    rng = np.random.default_rng(5)
    errors, samples = [], []
    for _ in range(200):
        noise_pa = rng.normal(0.0, 40.0, 100)  # the SITL's Bar30
        state = EstimatorState()
        for k, noise in enumerate(noise_pa):
            state = estimate_step(CONFIG, state, frame(k, pressure_pa=SURFACE_PA + float(noise)),
                                  None, False)
        assert state.surface is not None and state.surface.closed
        samples.append(state.surface.samples)
        errors.append(state.surface_pressure_pa - SURFACE_PA)
    assert np.median(samples) == 26, "0 .. 0.5 s; a rare noisy sample ends a fit early"
    # One sample alone is 40 Pa at 1 sigma (27 Pa of median error); the mean of 26, 8 Pa (5)
    assert float(np.median(np.abs(errors))) < 8.0, "one sample alone has the Bar30's whole noise"


def test_a_vehicle_moving_at_boot_has_its_zero_where_it_started() -> None:
    state = _run([0.2 + 0.1 * 0.02 * k for k in range(100)])  # descending at 0.1 m/s
    np.testing.assert_allclose(state.surface_pressure_pa, SURFACE_PA + RHO * G * 0.2, atol=1e-6)


def test_a_vehicle_pushed_down_after_boot_ends_the_fit() -> None:
    state = _run([0.0] * 15 + [0.01 * k for k in range(1, 30)])  # pushed down at 0.5 m/s
    assert state.surface is not None and state.surface.closed and state.surface.samples < 20
    assert abs(depth_from_pressure_m(state.surface_pressure_pa, SURFACE_PA, RHO)) < 0.004


def test_the_fit_ends_when_told() -> None:
    state = end_surface_fit(_run([0.0] * 5))
    state = _run([0.1] * 5, state)
    np.testing.assert_allclose(state.surface_pressure_pa, SURFACE_PA, atol=1e-6)


def test_a_spike_at_boot_stays_out_of_the_zero() -> None:
    depths = [0.0] * 50
    depths[5] = 0.2
    state = _run(depths)
    np.testing.assert_allclose(state.surface_pressure_pa, SURFACE_PA, atol=1e-6)


def test_tracker_follows_a_descent_without_lag_and_smooths_noise() -> None:
    rate = 0.1
    state = _run([rate * 0.02 * k for k in range(1500)])  # 30 s at 0.1 m/s
    assert state.estimate is not None
    np.testing.assert_allclose(state.estimate.depth_m, rate * 0.02 * 1499, atol=1e-6)
    np.testing.assert_allclose(state.estimate.depth_rate_m_s, rate, atol=1e-6)
    rng = np.random.default_rng(3)
    noisy = list(1.0 + rng.normal(0.0, 0.004, 3000))  # the Bar30's ~4 mm
    state = _run(noisy)
    assert state.estimate is not None
    rates = []
    for k in range(500):
        state = estimate_step(CONFIG, state, frame(3000 + k, depth_m=1.0 + rng.normal(0, 0.004)),
                              None, False)
        assert state.estimate is not None
        rates.append(state.estimate.depth_rate_m_s)
    assert float(np.std(rates)) < 0.003, "raw differences would be ~0.28 m/s"


def test_recapture_surface_zeroes_depth() -> None:
    state = _run([0.05] * 10)
    state = _run([0.05 + 0.0] * 10, state)
    state = recapture_surface(state, RHO)
    assert state.estimate is not None and state.estimate.depth_m == 0.0
    state = _run([0.05] * 5, state)
    assert state.estimate is not None
    np.testing.assert_allclose(state.estimate.depth_m, 0.0, atol=1e-9)


def test_recapture_averages_the_new_surface_again() -> None:
    state = _run([0.3] * 60)
    state = recapture_surface(state, RHO)
    state = _run([0.3 + 0.01 * 0.02 * k for k in range(1, 61)], state)  # sinking at 1 cm/s
    assert state.surface is not None and state.surface.samples == 26
    np.testing.assert_allclose(state.surface_pressure_pa,
                               SURFACE_PA + RHO * G * 0.3, rtol=0, atol=1e-6)


def test_attitude_from_quaternion() -> None:
    roll, pitch, yaw = quaternion_to_euler(quat_from_euler(0.3, -0.2, 1.0))
    np.testing.assert_allclose((roll, pitch, yaw), (0.3, -0.2, 1.0), atol=1e-12)


def test_invalid_imu_keeps_the_last_attitude() -> None:
    state = estimate_step(CONFIG, EstimatorState(), frame(0, roll_rad=0.1), None, False)
    state = estimate_step(CONFIG, state, frame(1, quat_wxyz=(2.0, 0.0, 0.0, 0.0)), None, False)
    assert state.estimate is not None
    assert not state.estimate.imu_valid
    np.testing.assert_allclose(state.estimate.roll_rad, 0.1, rtol=1e-12)
    np.testing.assert_allclose(state.estimate.imu_age_s, 0.02)


def test_unmeasured_pistons_move_at_actuator_speed_and_hold() -> None:
    nan4 = (math.nan,) * 4
    state = estimate_step(CONFIG, EstimatorState(), frame(0, piston_mm=nan4), None, False)
    assert state.estimate is not None and all(math.isnan(p) for p in state.estimate.piston_mm)
    target = (60.0, 40.0, 50.0, 50.0)
    state = estimate_step(CONFIG, state, frame(1, piston_mm=nan4), target, False)
    assert state.estimate is not None and state.estimate.piston_mm == target, "starts at target"
    state = estimate_step(CONFIG, state, frame(2, piston_mm=(50.0, 50.0, math.nan, 80.0)),
                          (100.0,) * 4, False)
    assert state.estimate is not None
    assert state.estimate.piston_mm[:2] == (50.0, 50.0) and state.estimate.piston_mm[3] == 80.0
    np.testing.assert_allclose(state.estimate.piston_mm[2], 50.0 + 4.8 * 0.02)
    state = estimate_step(CONFIG, state, frame(3, piston_mm=nan4), (0.0,) * 4, True)
    assert state.estimate is not None
    np.testing.assert_allclose(state.estimate.piston_mm, (50.0, 50.0, 50.096, 80.0))
