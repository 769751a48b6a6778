"""The quiet hold's buoyancy estimate (autopilot.core.buoyancy_fit): the heave equation fitted to
the depth recovers the offset within the error it states, and the rolling fit's window stays
within its span."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.core.buoyancy_fit import BuoyancyFit, RollingBuoyancyFit
from autopilot.core.heave import HeaveModel

MODEL = HeaveModel(mass_kg=32.0, linear_n_s_m=1.6, quadratic_kg_m=90.0, authority_n_mm=0.1,
                   rate_mm_s=4.8)
TICK_S = 0.02


def _fly(fit: BuoyancyFit | RollingBuoyancyFit, seconds: float, offset_n: float,
         force_n: float, noise_m: float, rng: np.random.Generator,
         start: tuple[float, float] = (0.5, 0.002)) -> tuple[float, float]:
    """The model's own heave from `start` (depth m, rate m/s; 0.5 m, sinking at 2 mm/s) under
    force_n + offset_n, its depth measured with noise_m of white noise; where it ends."""
    depth, rate = start
    for _ in range(round(seconds / TICK_S)):
        fit.add(MODEL, depth + rng.normal(0.0, noise_m), rate, force_n, TICK_S)
        accel = (force_n + offset_n - MODEL.drag_n(rate)) / MODEL.mass_kg
        depth += rate * TICK_S + 0.5 * accel * TICK_S * TICK_S
        rate += accel * TICK_S
    return depth, rate


def test_the_fit_recovers_the_offset_within_the_error_it_states() -> None:
    rng = np.random.default_rng(3)
    errors, sigmas = [], []
    for _ in range(20):
        fit = BuoyancyFit()
        _fly(fit, 10.0, -0.037, 0.03, 0.003, rng)
        result = fit.offset()
        assert result is not None
        errors.append(result[0] + 0.037)
        sigmas.append(result[1])
    # 10 s of 3 mm noise: about 1 mN, where the 0.4 rad/s observer is 5-20 mN off.
    assert float(np.sqrt(np.mean(np.square(errors)))) < 0.002
    assert float(np.mean(sigmas)) == pytest.approx(float(np.sqrt(np.mean(np.square(errors)))),
                                                   rel=0.5)


def test_no_estimate_before_the_window_holds_samples_and_none_after_a_restart() -> None:
    fit = BuoyancyFit()
    assert fit.offset() is None
    _fly(fit, 2.0, 0.0, 0.0, 0.003, np.random.default_rng(1))
    assert fit.offset() is not None and fit.window_s == pytest.approx(2.0 - TICK_S)
    fit.restart()
    assert fit.offset() is None and fit.window_s == 0.0


def test_the_rolling_fit_rests_on_half_a_span_to_a_span() -> None:
    fit = RollingBuoyancyFit(20.0)
    rng = np.random.default_rng(2)
    windows = []
    state = (0.5, 0.002)
    for _ in range(60):  # 0.01 N heavy, the pistons moving a little all along
        state = _fly(fit, 1.0, 0.01, -0.01 + 0.001 * rng.normal(), 0.003, rng, state)
        windows.append(fit.window_s)
    assert max(windows) <= 20.0 + TICK_S
    assert min(windows[20:]) >= 10.0 - TICK_S
    result = fit.offset()
    assert result is not None and result[0] == pytest.approx(0.01, abs=0.002)
