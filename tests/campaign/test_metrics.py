"""compute_metrics on traces whose figures are known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.failsafe import Failsafe
from autopilot.core.state import Mode
from sitl.campaign.metrics import Bands, Trace, compute_metrics


def _trace(depth: np.ndarray, target: np.ndarray, **overrides: np.ndarray) -> Trace:
    count = len(depth)
    zeros = np.zeros(count)
    columns = dict(
        t_s=np.arange(count) * 0.02, depth_m=depth, roll_rad=zeros, pitch_rad=zeros,
        target_depth_m=target, target_roll_rad=zeros, target_pitch_rad=zeros,
        mode=np.full(count, float(Mode.ALT_HOLD)), mission_seq=zeros, failsafe_bits=zeros,
        travel_mm=np.linspace(0.0, 40.0, count), moving_s=np.linspace(0.0, 2.0, count),
        energy_j=np.linspace(0.0, 12.0, count))
    columns.update(overrides)
    return Trace(**columns)


def test_a_step_with_overshoot_settles_when_it_stays_in_the_band() -> None:
    t = np.arange(1001) * 0.02  # 20 s
    # 0 -> 0.5 m: first order with 3 s time constant, plus an overshoot bump of 8 cm at 10 s.
    depth = 0.5 * (1 - np.exp(-t / 3.0)) + 0.08 * np.exp(-((t - 10.0) / 1.0) ** 2)
    target = np.where(t < 0.0, np.nan, 0.5)
    metrics = compute_metrics(_trace(depth, target), Bands(depth_m=0.05))
    outside = np.nonzero(np.abs(depth - 0.5) > 0.05)[0]
    assert metrics["settling_time_s"] == pytest.approx(t[outside[-1] + 1])
    assert metrics["overshoot_m"] == pytest.approx(np.max(depth - 0.5))
    hold = depth[outside[-1] + 1:] - 0.5
    assert metrics["rms_depth_error_m"] == pytest.approx(math.sqrt(np.mean(hold**2)))
    assert metrics["piston_travel_mm"] == pytest.approx(40.0)
    assert metrics["piston_moving_fraction"] == pytest.approx(2.0 / (4 * 20.0))
    assert metrics["energy_j"] == pytest.approx(12.0)
    assert metrics["unsettled_steps"] == 0 and metrics["mission_complete"] is None


def test_a_step_that_never_settles_has_no_settling_time() -> None:
    t = np.arange(500) * 0.02
    metrics = compute_metrics(_trace(0.1 * t / t[-1], np.full(500, 0.5)))
    assert metrics["settling_time_s"] is None and metrics["unsettled_steps"] == 1


def test_roll_error_failsafes_and_the_mission() -> None:
    count = 600
    t = np.arange(count) * 0.02
    roll_target = np.where(t < 4.0, 0.0, math.radians(10.0))
    roll = np.where(t < 4.0, 0.0, math.radians(10.0) * (1 - np.exp(-(t - 4.0))))
    roll[-1] += math.radians(1.5)  # a late error inside the 2 deg band
    bits = np.zeros(count)
    bits[100:150] = 1 << Failsafe.LEAK.value
    bits[300:320] = 1 << Failsafe.LEAK.value
    seq = np.where(t < 10.0, 0.0, 3.0)
    mode = np.full(count, float(Mode.AUTO))
    metrics = compute_metrics(Trace(
        t_s=t, depth_m=np.zeros(count), roll_rad=roll, pitch_rad=np.zeros(count),
        target_depth_m=np.full(count, np.nan), target_roll_rad=roll_target,
        target_pitch_rad=np.zeros(count), mode=mode, mission_seq=seq, failsafe_bits=bits,
        travel_mm=np.zeros(count), moving_s=np.zeros(count), energy_j=np.zeros(count),
        mission_total=3))
    # The 10 deg step's segment runs from 4 s to the end; its second half's largest error is
    # the late 1.5 deg (less the 0.003 deg the exponential has left by then).
    assert metrics["max_roll_error_deg"] == pytest.approx(1.5, abs=0.01)
    assert metrics["settling_time_s"] is None and metrics["rms_depth_error_m"] is None
    assert metrics["failsafes"] == ["LEAK"] and metrics["failsafe_events"] == 2
    assert metrics["mission_complete"] is True
    assert metrics["mission_time_s"] == pytest.approx(10.0)
