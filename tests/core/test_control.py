"""PID behaviours (simulated time) and the two controllers' use of the bounded allocation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.control import (
    Allocation,
    ControllerState,
    PidGains,
    PidState,
    controller_bumpless,
    controller_step,
    pid_bumpless,
    pid_step,
)
from autopilot.core.params import ControllerType
from autopilot.core.setpoints import Measurement, Targets
from autopilot.model.allocation import (
    AllocationWeights,
    allocation_matrix,
    hover_bias_g0,
    stroke_limits_mm,
    trim_pinv,
)
from autopilot.model.hydrostatics import FRESH_WATER_KG_M3
from autopilot.model.vehicle import load_vehicle

DT_S = 0.02
GAINS = PidGains(kp=2.0, ki=0.5, kd=3.0, imax_mm=10.0, d_filter_hz=1.0)
WEIGHTS = AllocationWeights(heave=1.0, roll=100.0, pitch=100.0)
LEVEL = Targets(0.0, 0.0, 0.0)
LEVEL_MEASURED = Measurement(0.0, 0.0, 0.0)


def _allocation() -> Allocation:
    model = load_vehicle()
    lower, upper = stroke_limits_mm(model)
    rho = FRESH_WATER_KG_M3
    return Allocation.build(allocation_matrix(model, rho), hover_bias_g0(model, rho),
                            trim_pinv(model, rho), lower, upper)


def test_proportional_and_integral_terms() -> None:
    gains = PidGains(kp=2.0, ki=0.5, kd=0.0, imax_mm=10.0, d_filter_hz=1.0)
    state = PidState()
    for _ in range(50):  # one second at error 1
        terms, state = pid_step(gains, state, 1.0, 0.0, DT_S, 100.0)
    assert terms.p_mm == 2.0
    np.testing.assert_allclose(terms.i_mm, 0.5, rtol=1e-12)
    np.testing.assert_allclose(terms.output_mm, 2.5, rtol=1e-12)


def test_integrator_limited_to_imax() -> None:
    state = PidState()
    for _ in range(5000):  # 100 s at error 1 would integrate to 50 mm
        terms, state = pid_step(GAINS, state, 1.0, 1.0 - 1.0, DT_S, 100.0)
    assert terms.i_mm == GAINS.imax_mm


def test_derivative_on_measurement_has_no_setpoint_kick() -> None:
    state = PidState()
    for _ in range(10):
        terms, state = pid_step(GAINS, state, 0.0, 0.0, DT_S, 100.0)
    terms, state = pid_step(GAINS, state, 5.0, 0.0, DT_S, 100.0)  # set point jumps by 5
    assert terms.d_mm == 0.0
    assert terms.p_mm == 10.0


def test_derivative_is_filtered_measured_rate() -> None:
    """A ramp of 0.1 units/s: the filtered rate approaches 0.1 with the filter's time constant."""
    state = PidState()
    tau_s = 1.0 / (2.0 * math.pi * GAINS.d_filter_hz)
    alpha = DT_S / (DT_S + tau_s)
    for k in range(200):
        terms, state = pid_step(GAINS, state, 0.0, 0.1 * k * DT_S, DT_S, 100.0)
    expected_rate = 0.1 * (1.0 - (1.0 - alpha) ** 199)
    np.testing.assert_allclose(state.rate, expected_rate, rtol=1e-9)
    np.testing.assert_allclose(terms.d_mm, -GAINS.kd * expected_rate, rtol=1e-9)
    # one noisy step of 0.01 moves the derivative by only alpha of its raw value
    before = state.rate
    _, noisy = pid_step(GAINS, state, 0.0, 0.1 * 199 * DT_S + 0.01, DT_S, 100.0)
    np.testing.assert_allclose(noisy.rate - before, alpha * (0.01 / DT_S - before), rtol=1e-9)


def test_output_clamped_to_stroke() -> None:
    terms, _ = pid_step(GAINS, PidState(), 100.0, 0.0, DT_S, 50.0)
    assert terms.p_mm == 200.0
    assert terms.output_mm == 50.0
    terms, _ = pid_step(GAINS, PidState(), -100.0, 0.0, DT_S, 50.0)
    assert terms.output_mm == -50.0


def test_anti_windup_blocks_integration_only_towards_the_unmet_side() -> None:
    state = PidState(integrator_mm=1.0, last_measurement=0.0)
    up, _ = pid_step(GAINS, state, 1.0, 0.0, DT_S, 100.0, blocked=+1)
    assert up.i_mm == 1.0  # more output could not be delivered: no growth
    down, _ = pid_step(GAINS, state, -1.0, 0.0, DT_S, 100.0, blocked=+1)
    np.testing.assert_allclose(down.i_mm, 1.0 - 0.5 * DT_S)  # unwinding is allowed
    low, _ = pid_step(GAINS, state, -1.0, 0.0, DT_S, 100.0, blocked=-1)
    assert low.i_mm == 1.0
    free, _ = pid_step(GAINS, state, 1.0, 0.0, DT_S, 100.0, blocked=0)
    np.testing.assert_allclose(free.i_mm, 1.0 + 0.5 * DT_S)


def test_anti_windup_while_output_clamped() -> None:
    state = PidState()
    for _ in range(500):
        terms, state = pid_step(GAINS, state, 100.0, 0.0, DT_S, 50.0)
    assert terms.i_mm == 0.0, "P alone saturates the output: the integrator stays put"


def test_zero_dt_repeats_without_integrating() -> None:
    state = PidState(integrator_mm=2.0, last_measurement=0.5, rate=0.1)
    terms, new = pid_step(GAINS, state, 1.0, 0.5, 0.0, 100.0)
    assert new.integrator_mm == 2.0 and new.rate == 0.1
    np.testing.assert_allclose(terms.output_mm, 2.0 * 0.5 + 2.0 - 3.0 * 0.1)


def test_bumpless_transfer_continues_from_the_given_output() -> None:
    state = pid_bumpless(GAINS, target=1.0, measurement=0.2, output_mm=4.0)
    np.testing.assert_allclose(state.integrator_mm, 4.0 - 2.0 * 0.8)
    terms, _ = pid_step(GAINS, state, 1.0, 0.2, DT_S, 100.0)
    np.testing.assert_allclose(terms.output_mm, 4.0 + 0.5 * 0.8 * DT_S, rtol=1e-12)


def test_mixer_is_the_papers_pattern_with_signs_from_b() -> None:
    allocation = _allocation()
    paper = np.array([[1, -1, 1], [1, -1, -1], [1, 1, -1], [1, 1, 1]], dtype=float)
    # same pattern up to one sign per column; depth column retracts all (deeper)
    for j in range(3):
        column_sign = allocation.mixer[0, j] * paper[0, j]
        np.testing.assert_array_equal(allocation.mixer[:, j], column_sign * paper[:, j])
    np.testing.assert_array_equal(allocation.mixer[:, 0], [-1, -1, -1, -1])
    np.testing.assert_array_equal(allocation.mixer[:, 1], [1, 1, -1, -1])  # left out: roll right
    np.testing.assert_array_equal(allocation.mixer[:, 2], [1, -1, -1, 1])  # front out: nose up
    assert np.all(allocation.authority > 0.0)


@pytest.mark.parametrize("kind", list(ControllerType))
def test_level_at_target_commands_trim(kind: ControllerType) -> None:
    allocation = _allocation()
    gains = (GAINS, GAINS, GAINS)
    output, _ = controller_step(kind, allocation, gains=gains, weights=WEIGHTS,
                                state=ControllerState(), targets=LEVEL, measured=LEVEL_MEASURED,
                                feed_forward=np.zeros(3), dt_s=DT_S)
    np.testing.assert_allclose(output.stroke_mm, allocation.trim_mm, atol=1e-3)
    assert output.blocked == (0, 0, 0)


def test_paper_mixer_goes_through_the_bounded_allocation() -> None:
    """A huge roll demand: u_OL + M v leaves the stroke, the command stays inside, the roll
    axis is reported blocked and its integrator does not wind up."""
    allocation = _allocation()
    gains = (GAINS, PidGains(500.0, 50.0, 0.0, 50.0, 1.0), GAINS)
    state = ControllerState()
    for _ in range(50):
        output, state = controller_step(
            ControllerType.PAPER_MIXER, allocation, gains=gains, weights=WEIGHTS, state=state,
            targets=Targets(0.0, 0.5, 0.0), measured=LEVEL_MEASURED, feed_forward=np.zeros(3),
            dt_s=DT_S,
        )
    assert np.all(output.stroke_mm >= allocation.lower_mm - 1e-9)
    assert np.all(output.stroke_mm <= allocation.upper_mm + 1e-9)
    assert output.terms[1].output_mm == 100.0  # clamped to the stroke span
    wanted = allocation.wrench(allocation.trim_mm + allocation.mixer @ [0.0, 100.0, 0.0])
    np.testing.assert_allclose(output.wrench_wanted, wanted)
    assert output.blocked[1] == +1
    np.testing.assert_allclose(output.stroke_mm, [100.0, 100.0, 0.0, 0.0], atol=1e-6)
    assert state.pids[1].integrator_mm == 0.0


def test_wrench_controller_feeds_the_restoring_moment_forward() -> None:
    """With no error, the wanted wrench is the feed-forward, and the allocation meets it."""
    allocation = _allocation()
    feed_forward = np.array([0.0, 0.1, -0.05])
    output, _ = controller_step(ControllerType.WRENCH, allocation, gains=(GAINS, GAINS, GAINS),
                                weights=WEIGHTS, state=ControllerState(), targets=LEVEL,
                                measured=LEVEL_MEASURED, feed_forward=feed_forward, dt_s=DT_S)
    np.testing.assert_allclose(output.wrench_wanted, feed_forward)
    np.testing.assert_allclose(output.wrench_achieved, feed_forward, atol=1e-6)
    delta = output.stroke_mm - allocation.trim_mm
    np.testing.assert_allclose(allocation.b[[3, 4]] @ delta, [0.1, -0.05], atol=1e-6)


@pytest.mark.parametrize("kind", list(ControllerType))
def test_controller_bumpless_from_any_stroke(kind: ControllerType) -> None:
    allocation = _allocation()
    gains = (GAINS, GAINS, GAINS)
    start = np.array([30.0, 40.0, 55.0, 45.0])
    targets, measured = Targets(0.5, 0.1, -0.1), Measurement(0.4, 0.05, -0.02)
    state = controller_bumpless(kind, allocation, gains=gains, targets=targets, measured=measured,
                                feed_forward=np.zeros(3), stroke_mm=start)
    output, _ = controller_step(kind, allocation, gains=gains, weights=WEIGHTS, state=state,
                                targets=targets, measured=measured, feed_forward=np.zeros(3),
                                dt_s=0.0)
    # the command continues from the wrench of the stroke in force (up to the null space)
    np.testing.assert_allclose(output.wrench_achieved, allocation.wrench(start), atol=1e-6)
