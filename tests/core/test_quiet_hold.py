"""The quiet hold's policy (autopilot.core.quiet_hold): steps sized from the buoyancy error,
deadband with hysteresis, the minimum interval, the smallest step there is (closed loop:
tests/closed_loop/test_quiet_hold.py)."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.core.heave import HeaveModel, ObserverState
from autopilot.core.quiet_hold import (
    BRAKE_ROOM_SHARE,
    EARLY_AFTER_S,
    MIN_STEP_MM,
    OBSERVER_SETTLE_S,
    QuietHold,
    QuietHoldSettings,
    directed,
    distribute,
    predicted_error_m,
    step_for,
)

MODEL = HeaveModel(mass_kg=32.0, linear_n_s_m=1.6, quadratic_kg_m=90.0, authority_n_mm=0.1,
                   rate_mm_s=4.8)
SETTINGS = QuietHoldSettings(deadband_m=0.01, hysteresis=0.5, interval_s=10.0, step_max_mm=3.0)
COLUMN = np.array([-1.0, -1.0, -1.0, -1.0])
RELEASE_M = 0.03


def test_a_step_cancels_the_buoyancy_error_and_brakes_the_drift() -> None:
    # At the target and at rest, 0.02 N heavy: the step takes the 0.02 N out (0.2 mm).
    assert step_for(MODEL, 0.0, 0.0, 0.02, SETTINGS, RELEASE_M) == pytest.approx(-0.2, abs=0.01)
    # 1 cm deep, at rest, neutral: on a slow return one interval from now,
    # a = -(w + (e + w T) / 3T) / (T + T / 6).
    accel = -(0.0 + 0.01 / 30.0) / (10.0 + 10.0 / 6.0)
    assert step_for(MODEL, 0.01, 0.0, 0.0, SETTINGS, RELEASE_M) == pytest.approx(
        32.0 * accel / 0.1)
    # 8 mm deep, sinking at 3 mm/s: stopped before half of HOVER_BAND (1.5 cm), in the 7 mm
    # left, w^2 / (2 x 7 mm), less the drag that helps.
    brake = 0.003 ** 2 / (2 * 0.007)
    assert step_for(MODEL, 0.008, 0.003, 0.0, SETTINGS, RELEASE_M) == pytest.approx(
        (32.0 * -brake + MODEL.drag_n(0.003)) / 0.1)
    # 2 cm deep (past half the band), sinking at 3 mm/s: braked as if 6 mm were left (a fifth
    # of HOVER_BAND), not harder.
    brake = 0.003 ** 2 / (2 * BRAKE_ROOM_SHARE * RELEASE_M)
    assert step_for(MODEL, 0.02, 0.003, 0.0, SETTINGS, RELEASE_M) == pytest.approx(
        (32.0 * -brake + MODEL.drag_n(0.003)) / 0.1)
    # Clamped to HOLD_STEP_MAX.
    assert step_for(MODEL, 0.0, 0.0, 5.0, SETTINGS, RELEASE_M) == -3.0


def test_the_prediction_is_the_drift_under_the_forces_of_now() -> None:
    # 0.032 N heavy at rest: a = 1 mm/s^2, 5 cm in 10 s.
    assert predicted_error_m(MODEL, 0.0, 0.0, 0.032, 10.0) == pytest.approx(0.05)
    assert predicted_error_m(MODEL, 0.01, -0.001, 0.0, 10.0) == pytest.approx(
        0.01 - 0.01 + 0.5 * (MODEL.drag_n(0.001) / 32.0) * 100.0)


def test_a_step_goes_on_as_few_pistons_as_keep_each_move_above_the_boards_deadband() -> None:
    # 0.1 mm of the column is 0.4 mm of stroke in all: one piston, in turn from `first`.
    np.testing.assert_allclose(distribute(0.1, COLUMN, 2), [0.0, 0.0, -0.4, 0.0])
    np.testing.assert_allclose(distribute(0.25, COLUMN, 3), [-0.5, 0.0, 0.0, -0.5])
    np.testing.assert_allclose(distribute(-1.0, COLUMN, 0), [1.0, 1.0, 1.0, 1.0])
    # Under one MIN_STEP_MM in all: rounded to one piston's smallest move, or to none.
    np.testing.assert_allclose(distribute(0.06, COLUMN, 1), [0.0, -MIN_STEP_MM, 0.0, 0.0])
    assert not np.any(distribute(0.04, COLUMN, 0))


def test_off_the_target_a_step_goes_the_way_the_measured_drift_says() -> None:
    least = MIN_STEP_MM / 4  # mm of the column (positive down): 0.1
    # 8 mm deep (beyond the 5 mm of hysteresis) and not seen coming back: a step away from the
    # target (down), which only the buoyancy estimate asks for, is dropped.
    assert directed(0.2, 0.008, False, 0.005, 0.01, least) == 0.0
    # The same once the vehicle is seen coming back: it brakes the return.
    assert directed(0.2, 0.008, True, 0.005, 0.01, least) == 0.2
    # Towards the target: as the plan sizes it, at least the smallest step outside the deadband.
    assert directed(-0.2, 0.008, False, 0.005, 0.01, least) == -0.2
    assert directed(-0.05, 0.012, False, 0.005, 0.01, least) == -least
    assert directed(0.2, -0.012, False, 0.005, 0.01, least) == 0.2
    # Outside the deadband and not coming back, a step away becomes the smallest one towards.
    assert directed(0.2, 0.012, False, 0.005, 0.01, least) == -least
    # Within the hysteresis band the plan's step stands either way.
    assert directed(0.2, 0.003, False, 0.005, 0.01, least) == 0.2


def test_a_step_away_from_the_target_waits_until_the_vehicle_is_seen_coming_back() -> None:
    # 1.2 cm deep and at rest, the estimate 0.03 N light (about to rise): the plan would brake
    # a return that has not begun; the vehicle not seen coming back, the step goes up instead,
    # the smallest one (the pistons go out: the column is -1).
    hold = QuietHold()
    hold.take_over(ObserverState(0.512, 0.0, 0.0))
    steps = _hold(hold, 0.0, 1.0, 0.512, 0.0, -0.03)
    assert [round(t, 2) for t, _ in steps] == [0.0]
    np.testing.assert_allclose(steps[0][1], [MIN_STEP_MM, 0.0, 0.0, 0.0])


def test_a_vehicle_moving_back_fast_enough_is_seen_coming_back() -> None:
    # The same, rising at 1 mm/s (twice RETURN_RATE_M_S): coming back, so the plan's step,
    # braking the return (the pistons go in), stands.
    hold = QuietHold()
    hold.take_over(ObserverState(0.512, -0.001, 0.0))
    steps = _hold(hold, 0.0, 1.0, 0.512, -0.001, -0.03)
    assert [round(t, 2) for t, _ in steps] == [0.0]
    expected = step_for(MODEL, 0.012, -0.001, -0.03, SETTINGS, RELEASE_M)
    assert 0.2 < expected < 0.4
    assert np.sum(steps[0][1]) == pytest.approx(-4 * expected, rel=0.1)


def _hold(hold: QuietHold, t0_s: float, seconds: float, depth_m: float, rate_m_s: float,
          force_n: float) -> list[tuple[float, np.ndarray]]:
    """Feed a hold a vehicle at a fixed depth and speed (the observer believes it: its model's
    force balances the drag); returns the steps made."""
    steps = []
    for k in range(round(seconds / 0.02)):
        now = t0_s + 0.02 * k
        hold.observe(MODEL, depth_m, rate_m_s, force_n, 0.02)
        moves = hold.step(SETTINGS, COLUMN, 0.5, RELEASE_M, now)
        if np.any(moves):
            steps.append((now, moves))
    return steps


def test_no_step_within_the_deadband_and_none_sooner_than_the_interval() -> None:
    hold = QuietHold()
    assert _hold(hold, 0.0, 60.0, 0.505, 0.0, 0.0) == [], "5 mm off, at rest: within 1 cm"
    assert hold.last is not None and not hold.last.correcting
    hold = QuietHold()
    steps = _hold(hold, 0.0, 35.0, 0.512, 0.0, 0.0)  # 1.2 cm deep, at rest: return slowly
    assert [round(t, 2) for t, _ in steps] == [OBSERVER_SETTLE_S, OBSERVER_SETTLE_S + 10.0,
                                               OBSERVER_SETTLE_S + 20.0]
    assert all(np.all(moves >= 0.0) for _, moves in steps), "lighter: the pistons go out"
    assert hold.stepped
    hold.end()
    assert not hold.stepped and hold.last is None


def test_an_estimate_taken_over_steps_at_once_and_is_handed_back() -> None:
    # CTRL_TYPE 2's observer, converged, hands its estimate over as the hold begins: 1.2 cm
    # deep, at rest, the first step need not wait OBSERVER_SETTLE_S.
    hold = QuietHold()
    handed = ObserverState(0.512, 0.0, 0.0)
    hold.take_over(handed)
    assert hold.observer == handed and not hold.begun
    steps = _hold(hold, 0.0, 12.0, 0.512, 0.0, 0.0)
    assert [round(t, 2) for t, _ in steps] == [0.0, 10.0]
    assert hold.begun and hold.observer is not None
    assert hold.observer.depth_m == pytest.approx(0.512, abs=1e-3)
    hold.end()
    assert not hold.begun and hold.observer is not None, "the estimate outlives the hold"


def test_a_drift_that_would_end_the_hold_gets_its_step_early() -> None:
    hold = QuietHold()
    # 2 cm deep and sinking at 3 mm/s: at OBSERVER_SETTLE_S it would be past 2.1 cm before the
    # first regular step, so it comes at EARLY_AFTER_S.
    steps = _hold(hold, 0.0, 6.0, 0.52, 0.003, MODEL.drag_n(0.003))
    assert steps and steps[0][0] == pytest.approx(EARLY_AFTER_S)
