"""Set-point shaping, live-target checks, the modes' traits and the hover latch."""

from __future__ import annotations

import math

import pytest

from autopilot.core.hover import HoverBands, HoverLatch
from autopilot.core.modes import TRAITS
from autopilot.core.setpoints import Limits, SetPoints, Targets, measured_rates, target_refusal
from autopilot.core.state import Mode
from tests.core.pieces import estimate

LIMITS = Limits(max_depth_m=10.0, angle_max_deg=30.0, angle_max_rad=math.radians(30.0),
                depth_speed_max_m_s=0.05, depth_accel_max_m_s2=0.01,
                angle_rate_max_rad_s=math.radians(2.0))
BANDS = HoverBands(depth_m=0.02, attitude_deg=2.0, time_s=1.0)


def test_set_points_restart_on_the_measured_state_and_move_towards_the_targets() -> None:
    points = SetPoints()
    points.restart(estimate(depth_m=1.0, depth_rate_m_s=0.2, pitch_rad=0.1), LIMITS)
    assert points.current() == Targets(1.0, 0.0, 0.1)
    assert points.planned_rates().depth_m_s == 0.05, "the rate is held within the speed limit"
    points.targets = Targets(1.0, 0.0, 0.0)
    assert not points.arrived()
    points.advance(1.0, LIMITS)
    assert points.current().pitch_rad == pytest.approx(0.1 - math.radians(2.0))
    assert points.planned_rates().pitch_rad_s == pytest.approx(-math.radians(2.0))
    for _ in range(2000):
        points.advance(0.02, LIMITS)
    assert points.arrived() and points.planned_rates().depth_m_s == 0.0


def test_measured_rates_are_euler_rates() -> None:
    level = measured_rates(estimate(rate_body_rad_s=(0.1, 0.2, 0.3), depth_rate_m_s=0.04))
    assert (level.depth_m_s, level.roll_rad_s, level.pitch_rad_s) == (0.04, 0.1, 0.2)
    rolled = measured_rates(estimate(roll_rad=math.pi / 2, rate_body_rad_s=(0.0, 0.0, 0.3)))
    assert rolled.pitch_rad_s == pytest.approx(-0.3)  # yawing in the body is pitching


@pytest.mark.parametrize(("mode", "depth", "roll", "reason"), [
    (Mode.MANUAL, 1.0, None, "targets need GUIDED or ALT_HOLD, not MANUAL"),
    (Mode.ALT_HOLD, None, 0.1, "ALT_HOLD takes a depth target only; use GUIDED"),
    (Mode.GUIDED, 11.0, None, "depth 11.0 m outside 0..10 m"),
    (Mode.GUIDED, None, 0.6, "roll 0.6 rad beyond ANGLE_MAX 30 deg"),
    (Mode.GUIDED, 2.0, 0.1, None),
])
def test_live_targets_are_judged_before_they_are_taken(
        mode: Mode, depth: float | None, roll: float | None, reason: str | None) -> None:
    assert target_refusal(mode, LIMITS, depth, roll, None) == reason


def test_the_modes_traits() -> None:
    assert [m for m in Mode if TRAITS[m].hovers] == [Mode.ALT_HOLD, Mode.AUTO, Mode.GUIDED]
    assert {m for m in Mode if TRAITS[m].pilot_driven} == {Mode.MANUAL, Mode.STABILIZE}
    assert {m for m in Mode if TRAITS[m].closed_loop} == {
        Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO}
    assert not TRAITS[Mode.SURFACE].closed_loop and not TRAITS[Mode.STABILIZE].depth_target


def test_the_hover_latch_closes_after_settling_and_opens_on_a_new_target_or_drift() -> None:
    latch = HoverLatch()
    targets = Targets(1.0, 0.0, 0.0)
    for t_s in (0.0, 0.5):
        latch.consider(estimate(t_s, 1.005), targets, True, True, BANDS)
        assert not latch.hovering
    latch.consider(estimate(1.0, 1.005), targets, True, True, BANDS)
    assert latch.hovering and latch.holds(estimate(1.1, 1.015), targets, BANDS)
    assert not latch.holds(estimate(1.2, 1.025), targets, BANDS), "beyond the full band"
    assert not latch.hovering
    for t_s in (2.0, 3.0):
        latch.consider(estimate(t_s, 1.0), targets, True, True, BANDS)
    assert not latch.holds(estimate(3.1, 1.0), Targets(1.5, 0.0, 0.0), BANDS), "a new target"


def test_the_hover_latch_stays_open_when_not_settled_or_not_hovering() -> None:
    targets = Targets(1.0, 0.0, 0.0)
    cases = [
        (estimate(depth_m=1.015), True, True),  # beyond half the band
        (estimate(depth_rate_m_s=0.03), True, True),  # drifting across the band in time
        (estimate(), False, True),  # set points on their way
        (estimate(), True, False),  # a mode that does not hover
    ]
    for case, arrived, hovers in cases:
        latch = HoverLatch()
        for t_s in (0.0, 1.0, 2.0):
            latch.consider(estimate(t_s, case.depth_m, depth_rate_m_s=case.depth_rate_m_s),
                           targets, arrived, hovers, BANDS)
        assert not latch.hovering, case
