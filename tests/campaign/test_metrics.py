"""compute_metrics and sitl.moves on traces whose figures are known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.failsafe import Failsafe
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from sitl.campaign.metrics import (
    TABLE_METRICS,
    Bands,
    BoundMove,
    Trace,
    compute_metrics,
    move_bound_s,
)
from sitl.moves import move_figures
from sitl.plant import Plant, PlantConfig
from tests.closed_loop.harness import PAPER_STEP_BOUND_S, PERTURBED, settling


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


def test_the_table_figures_of_the_last_step_from_its_first_armed_tick() -> None:
    # 0 -> 0.17 m (a step), then from 10 s 0.17 -> 0.58 m: the move. Armed from 1 s on, so the
    # first step waits for it; the move's figures are the second step's only.
    t = np.arange(2501) * 0.02  # 50 s
    first = np.clip(0.17 * (t - 1.0) / 4.0, 0.0, 0.17)
    ramp = np.clip(0.41 * (t - 10.0) / 8.0, 0.0, 0.41)  # reaches 0.55 m (within 3 cm) at 17.4 s
    bump = 0.01 * np.exp(-((t - 19.0) / 0.5) ** 2)  # 1 cm past the target at 19 s
    depth = np.where(t < 10.0, first, 0.17 + ramp + bump)
    target = np.where(t < 10.0, 0.17, 0.58)
    roll = np.where((t > 12.0) & (t < 13.0), math.radians(0.8), 0.0)  # while moving
    pitch = np.where(t > 40.0, math.radians(2.0), 0.0)  # after settling: not counted
    # 2 mm/s from 30 s to 45 s, then still: 30 mm over the last 20 s, moving 3/4 of them.
    travel = np.where(t < 30.0, 0.0, (t - 30.0) * 2.0)
    travel[t >= 45.0] = travel[np.searchsorted(t, 45.0)]
    armed = (t >= 1.0).astype(float)
    trace = _trace(depth, target, roll_rad=roll, pitch_rad=pitch, travel_mm=travel,
                   armed=armed)
    metrics = compute_metrics(trace, Bands(depth_m=0.03, hold_tail_s=20.0), bound_s=7.4)
    entered = t[np.nonzero(np.abs(depth - 0.58) > 0.03)[0][-1] + 1]
    assert entered == pytest.approx(17.42, abs=0.02)
    assert metrics["move_settling_s"] == pytest.approx(entered - 10.0)
    assert metrics["move_bound_s"] == 7.4
    assert metrics["move_settling_ratio"] == pytest.approx((entered - 10.0) / 7.4)
    assert metrics["move_overshoot_m"] == pytest.approx(0.01, abs=1e-4)
    assert metrics["move_max_tilt_deg"] == pytest.approx(0.8)
    tail = t >= t[-1] - 20.0
    error = depth[tail] - 0.58
    assert metrics["hold_rms_m"] == pytest.approx(math.sqrt(np.mean(error**2)))
    assert metrics["hold_travel_mm_per_min"] == pytest.approx(30.0 / 20.0 * 60.0)
    moving = np.mean(np.diff(travel[tail]) > 1e-9)
    assert metrics["hold_moving_fraction"] == pytest.approx(moving)
    assert moving == pytest.approx(0.75, abs=0.01)
    # The existing figure counts both steps from their segments' first ticks.
    assert metrics["settling_time_s"] == pytest.approx(entered - 10.0)


def test_a_move_that_never_settles_and_a_run_without_a_step() -> None:
    t = np.arange(500) * 0.02
    metrics = compute_metrics(_trace(0.1 * t / t[-1], np.full(500, 0.5)), Bands(depth_m=0.03))
    assert metrics["move_settling_s"] is None and metrics["move_settling_ratio"] is None
    assert metrics["move_overshoot_m"] == 0.0 and metrics["move_bound_s"] is None
    still = compute_metrics(_trace(np.zeros(500), np.zeros(500)))
    assert all(still[name] is None for name in TABLE_METRICS)
    never_armed = compute_metrics(_trace(np.zeros(500), np.full(500, 0.5),
                                         armed=np.zeros(500)))
    assert all(never_armed[name] is None for name in TABLE_METRICS)


def test_the_figures_match_the_closed_loop_harness_definition() -> None:
    # sitl.moves is what tests/closed_loop/harness.settling computes: one definition.
    rows = np.zeros((1500, 6))
    rows[:, 0] = 5.0 + np.arange(1500) * 0.02
    rows[:, 1] = 0.5 * (1.0 - np.exp(-(rows[:, 0] - 5.0) / 4.0))
    rows[:, 2] = np.where(rows[:, 0] < 8.0, 0.3, -0.1)
    rows[:, 4] = np.cumsum(np.where(np.arange(1500) % 4 == 0, 0.5, 0.0))
    rows[:, 5] = rows[:, 0] >= 7.0
    figures = settling(rows, 1, 0.5, 0.0, 0.03, tail_s=10.0)
    direct = move_figures(rows[:, 0], rows[:, 1], 0.5, 0.0, 0.03, 10.0, rows[:, 4],
                          np.max(np.abs(rows[:, 2:4]), axis=1), rows[:, 5])
    assert figures == direct
    assert figures.submerged_tilt_deg == 0.3  # 7 s to 8 s
    assert figures.settling_s == pytest.approx(-4.0 * math.log(0.06), abs=0.02)
    assert figures.max_tilt_deg == 0.3 and figures.overshoot == 0.0
    assert figures.moving_fraction == pytest.approx(0.25, abs=0.01)
    assert figures.travel_mm_per_min == pytest.approx(0.5 / 4 / 0.02 * 60.0, rel=0.01)


def test_the_submerged_tilt_leaves_out_the_floating_attitude() -> None:
    # From floating at 4 degrees of pitch: fully under the water from 3 s; 0.4 degree of pitch
    # at 5 s while it descends; level from 6 s; settled at 12 s, 2 degrees at 15 s after it.
    t = np.arange(1001) * 0.02  # 20 s
    depth = np.clip(0.5 * (t - 2.0) / 9.0, 0.0, 0.5)
    pitch = np.radians(np.select([t < 3.0, (t > 4.9) & (t < 5.1), t > 15.0],
                                 [4.0 - t, 0.4, 2.0], 0.0))
    submerged = (t >= 3.0).astype(float)
    trace = _trace(depth, np.full(1001, 0.5), pitch_rad=pitch, submerged=submerged)
    metrics = compute_metrics(trace, Bands(depth_m=0.03, hold_tail_s=5.0))
    assert metrics["move_max_tilt_deg"] == pytest.approx(4.0)
    assert metrics["move_submerged_tilt_deg"] == pytest.approx(0.4)
    # Not known (no plant asked), or never under the water before it settled: no figure.
    unknown = compute_metrics(_trace(depth, np.full(1001, 0.5), pitch_rad=pitch),
                              Bands(depth_m=0.03, hold_tail_s=5.0))
    assert unknown["move_submerged_tilt_deg"] is None
    floating = compute_metrics(_trace(depth, np.full(1001, 0.5), pitch_rad=pitch,
                                      submerged=np.zeros(1001)),
                               Bands(depth_m=0.03, hold_tail_s=5.0))
    assert floating["move_submerged_tilt_deg"] is None


def test_the_plant_says_when_the_vehicle_is_fully_under_the_water() -> None:
    plant = Plant(load_vehicle(), PlantConfig(perturbation=PERTURBED, floor_depth_m=None))
    floating = plant.initial_state(None, (100.0,) * 4)
    assert not plant.fully_submerged(floating)  # the foam's top is out
    assert plant.fully_submerged(plant.initial_state(floating.depth_m + 0.05, (100.0,) * 4))
    tilted = plant.initial_state(floating.depth_m + 0.005, (100.0,) * 4, (0.0, 10.0, 0.0))
    assert not plant.fully_submerged(tilted)  # a corner comes out


def test_the_bound_of_the_papers_step_on_the_perturbed_plant_is_the_tables() -> None:
    plant = Plant(load_vehicle(), PlantConfig(perturbation=PERTURBED, floor_depth_m=None))
    zero = plant.initial_state(None, (100.0,) * 4).depth_m
    bound = move_bound_s(plant, BoundMove(zero + 0.17, zero + 0.58, None))
    assert bound == pytest.approx(PAPER_STEP_BOUND_S, abs=0.03)
    assert move_bound_s(plant, BoundMove(zero + 0.17, zero + 0.17, None)) is None  # no move
