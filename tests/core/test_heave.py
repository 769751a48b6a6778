"""The CTRL_TYPE 2 depth controller's pieces (autopilot.core.heave), on a simulated heave axis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.heave import (
    CAPTURE,
    DESCENT_TIMEOUT_S,
    SINKING_BELOW_M,
    SURFACE_LEAD_MM,
    DepthGoal,
    HeaveModel,
    HeaveSettings,
    Limits,
    ObserverState,
    Reference,
    heave_command,
    heave_resume,
    heave_start,
    heave_step,
    limits_for,
    observer_step,
    reference_step,
)

MODEL = HeaveModel(mass_kg=32.4, linear_n_s_m=1.62, quadratic_kg_m=88.0, authority_n_mm=0.1,
                   rate_mm_s=4.8)
DT = 0.02
HEAVIER_MM = -5.0 / MODEL.authority_n_mm + SURFACE_LEAD_MM
"""The column while getting heavier at the surface at a model force of -5 N: SURFACE_LEAD_MM
beyond the present strokes."""


def _fly(goal_m: float, seconds: float, start: Reference, margin: float = 0.8,
         room_mm: float = 45.0, goal_rate: float = 0.0) -> np.ndarray:
    limits = limits_for(MODEL, margin, room_mm)
    ref, rows, goal = start, [], goal_m
    for k in range(round(seconds / DT)):
        goal += goal_rate * DT
        ref = reference_step(ref, goal, goal_rate, limits, DT)
        rows.append((k * DT + DT, ref.depth_m, ref.rate_m_s, ref.accel_m_s2, goal))
    return np.array(rows)


def test_reference_arrives_at_rest_within_the_limits() -> None:
    rows = _fly(0.58, 20.0, Reference(0.17, 0.0, 0.0))
    limits = limits_for(MODEL, 0.8, 45.0)
    assert rows[-1, 1] == 0.58 and rows[-1, 2] == 0.0 and rows[-1, 3] == 0.0
    assert np.max(rows[:, 1]) <= 0.58 + 1e-9  # no overshoot
    assert np.max(np.abs(rows[:, 2])) <= limits.speed * 1.01  # J dt of chatter at a switch
    assert np.max(np.abs(rows[:, 3])) <= limits.accel + 1e-9
    # the buoyancy it asks for changes no faster than the margin's share of the pistons' rate
    force = MODEL.mass_kg * rows[:, 3] + np.array([MODEL.drag_n(w) for w in rows[:, 2]])
    moving = np.abs(rows[1:, 1] - 0.58) > CAPTURE[0]
    rate = np.abs(np.diff(force))[moving] / DT
    assert np.max(rate) <= 0.8 * MODEL.authority_n_mm * MODEL.rate_mm_s
    arrived = rows[np.nonzero(np.abs(rows[:, 1] - 0.58) > 1e-6)[0][-1] + 1, 0]
    assert 9.0 < arrived < 14.0


def test_reference_sized_from_the_pistons() -> None:
    fast = limits_for(MODEL, 0.8, 45.0)
    slow = limits_for(HeaveModel(32.4, 1.62, 88.0, 0.1, 2.4), 0.8, 45.0)
    assert slow.jerk == pytest.approx(fast.jerk / 2.0)
    assert slow.speed < fast.speed
    cramped = limits_for(MODEL, 0.8, 3.0)
    assert MODEL.mass_kg * cramped.accel + MODEL.drag_n(cramped.speed) <= 0.8 * 0.1 * 3.0
    assert limits_for(MODEL, 0.8, 45.0, speed_cap_m_s=0.01).speed == 0.01


def test_reference_follows_a_moving_goal_and_stops_at_a_leg_end() -> None:
    limits = limits_for(MODEL, 0.8, 45.0)
    ref, goal, rows = Reference(1.4, -0.05, 0.0), 1.4, []
    for _ in range(round(10.0 / DT)):  # a ramp it is on: followed, its rate fed forward
        goal -= 0.05 * DT
        ref = reference_step(ref, goal, -0.05, limits, DT)
        rows.append((ref.depth_m - goal, ref.rate_m_s))
    data = np.array(rows)
    assert np.max(np.abs(data[:, 0])) < 0.002 and np.max(np.abs(data[:, 1] + 0.05)) < 0.002
    capped = Limits(limits.jerk, limits.accel, 0.05)
    ref, low = Reference(1.4, 0.0, 0.0), 1.4
    for _ in range(round(40.0 / DT)):  # a leg planned to its end: no overshoot of its top
        ref = reference_step(ref, 0.4, 0.0, capped, DT)
        low = min(low, ref.depth_m)
    assert ref.depth_m == 0.4 and low >= 0.4 - 1e-6
    moved = _fly(0.2, 30.0, Reference(0.5, 0.04, 0.0))  # moving away from a goal behind it
    assert moved[-1, 1] == 0.2 and np.min(moved[:, 1]) >= 0.2 - 1e-6


def _plant(depth: float, rate: float, column_mm: float, offset_n: float) -> tuple[float, float]:
    force = MODEL.authority_n_mm * column_mm + offset_n - MODEL.drag_n(rate)
    rate += force / MODEL.mass_kg * DT
    return depth + rate * DT, rate


def test_observer_learns_the_buoyancy_offset() -> None:
    state = ObserverState(0.5, 0.0, 0.0)
    depth, rate, column = 0.5, 0.0, -31.0  # held 31 mm out: light by 3.1 N, offset +3.1 N
    for _ in range(round(20.0 / DT)):
        depth, rate = _plant(depth, rate, column, 3.1)
        state = observer_step(MODEL, state, depth, MODEL.authority_n_mm * column, 1.0, DT)
        column = -31.0 + 5.0 * math.sin(depth * 10.0)
    assert state.offset_n == pytest.approx(3.1, abs=0.05)
    assert state.depth_m == pytest.approx(depth, abs=1e-3)


def test_closed_loop_on_the_model_settles_without_overshoot() -> None:
    settings = HeaveSettings(0.8, 1.0, 0.5)
    depth, rate = 0.17, 0.0
    state = heave_start(MODEL, depth, rate, MODEL.authority_n_mm * -31.0)
    column, rows = -31.0, []
    for k in range(round(30.0 / DT)):
        terms, state = heave_step(MODEL, settings, state, DepthGoal(0.58), depth,
                                  MODEL.authority_n_mm * column, 19.0, 100.0, DT)
        column += max(-4.8 * DT, min(4.8 * DT, terms.column_mm - column))  # piston speed
        depth, rate = _plant(depth, rate, column, 3.1)
        rows.append((k * DT, depth))
    data = np.array(rows)
    outside = np.nonzero(np.abs(data[:, 1] - 0.58) > 0.03)[0]
    assert data[outside[-1] + 1, 0] < 13.0
    assert np.max(data[:, 1]) < 0.58 + 0.02
    assert abs(data[-1, 1] - 0.58) < 0.003
    assert state.observer.offset_n == pytest.approx(3.1, abs=0.1)


def test_start_is_bumpless() -> None:
    state = heave_start(MODEL, 0.4, 0.01, MODEL.authority_n_mm * 12.0)
    terms = heave_command(MODEL, state.reference, state.observer, 0.5, 100.0)
    assert terms.column_mm == pytest.approx(12.0)


def test_resume_from_a_held_estimate_is_bumpless_and_keeps_the_offset() -> None:
    # The quiet hold hands back 1.2 cm deep, sinking 2 mm/s, 0.3 N offset, strokes at 12 mm.
    held = ObserverState(0.512, 0.002, 0.3)
    state = heave_resume(MODEL, held, MODEL.authority_n_mm * 12.0)
    assert state.observer == held
    terms = heave_command(MODEL, state.reference, state.observer, 0.5, 100.0)
    assert terms.column_mm == pytest.approx(12.0)


def test_from_the_surface_heavy_until_it_sinks_then_back_to_neutral() -> None:
    settings = HeaveSettings(0.8, 1.0, 0.5)
    state = heave_start(MODEL, 0.0, 0.0, -5.0)
    terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), 0.0, -5.0, 45.0, 100.0, DT,
                              submerged=False)
    assert terms.column_mm == pytest.approx(HEAVIER_MM)
    assert state.at_surface and state.descent is None
    terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), SINKING_BELOW_M + 0.001, 0.5,
                              45.0, 100.0, DT, submerged=False)
    assert state.descent is not None
    assert terms.column_mm < 5.0  # back towards where the strokes passed neutral
    terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), 0.03, 0.0, 45.0, 100.0, DT)
    assert not state.at_surface and state.reference.depth_m > 0.03
    assert state.observer.offset_n > 0.0  # lighter than the model: neutral at a smaller column


def test_getting_heavier_at_the_surface_stops_at_the_stroke_end() -> None:
    state = heave_start(MODEL, 0.0, 0.0, 9.8)
    terms, _ = heave_step(MODEL, HeaveSettings(0.8, 1.0, 0.5), state, DepthGoal(0.5), 0.0, 9.8,
                          45.0, 100.0, DT, submerged=False)
    assert terms.column_mm == 100.0


def test_from_the_surface_a_zero_a_centimetre_off_and_a_false_start_do_not_stall_it() -> None:
    # The depth zero is one Bar30 sample at boot: the floating vehicle reads 8 mm, +-3 mm.
    settings = HeaveSettings(0.8, 1.0, 0.5)
    noise = np.random.default_rng(3).uniform(-0.003, 0.003, round(5.0 / DT))
    state = heave_start(MODEL, 0.008, 0.0, -5.0)
    for reading in 0.008 + noise:
        terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), float(reading), -5.0,
                                  45.0, 100.0, DT, submerged=False)
        assert terms.column_mm == pytest.approx(HEAVIER_MM), "noise is no descent"
    # A reading SINKING_BELOW_M deeper than it floats starts a descent that does not come:
    terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), 0.008 + 0.011, -5.0, 45.0,
                              100.0, DT, submerged=False)
    assert state.descent is not None and terms.column_mm < 100.0
    for _ in range(round(DESCENT_TIMEOUT_S / DT) + 1):
        terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), 0.008, -5.0, 45.0,
                                  100.0, DT, submerged=False)
    assert state.descent is None and terms.column_mm == pytest.approx(HEAVIER_MM), "heavier again"
    # Sinking past SURFACED_ABOVE_M before the descent was seen starts at the measured speed:
    terms, state = heave_step(MODEL, settings, state, DepthGoal(0.5), 0.021, 0.5, 45.0, 100.0,
                              DT, rate_m_s=0.03)
    assert not state.at_surface and state.reference.rate_m_s == pytest.approx(0.03, abs=1e-3)
