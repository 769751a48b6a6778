"""Set-point shaping: the targets asked for, and the set points the PIDs track on the way there.

The pistons move at about 4.8 mm/s, so a target is not handed to the PIDs as a step: the depth
follows a speed- and acceleration-limited profile that arrives at rest (`profile_step`, at
DEPTH_SPEED_MAX and DEPTH_ACCEL_MAX), roll and pitch slew at ANGLE_RATE_MAX (`slew_step`), a
rate the pistons can follow so that neither controller overshoots waiting for them. `SetPoints`
holds the requested targets and the shaped set points with their planned rates; `restart` puts
the set points on the measured state (bumpless), `advance` moves them one tick.
`target_refusal` judges live targets (GUIDED, ALT_HOLD) before they are taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.core.estimation import Estimate
from autopilot.core.state import Mode


@dataclass(frozen=True, slots=True)
class Targets:
    """Set points of the three axes: depth in m (positive down), roll and pitch in rad."""

    depth_m: float
    roll_rad: float
    pitch_rad: float

    def as_tuple(self) -> tuple[float, float, float]:
        """(depth, roll, pitch)."""
        return (self.depth_m, self.roll_rad, self.pitch_rad)


@dataclass(frozen=True, slots=True)
class Measurement:
    """The estimates of the three axes: depth in m (positive down), roll and pitch in rad."""

    depth_m: float
    roll_rad: float
    pitch_rad: float

    def as_tuple(self) -> tuple[float, float, float]:
        """(depth, roll, pitch)."""
        return (self.depth_m, self.roll_rad, self.pitch_rad)


@dataclass(frozen=True, slots=True)
class AxisRates:
    """Rates of the three axes: depth in m/s (positive descending), roll and pitch in rad/s."""

    depth_m_s: float
    roll_rad_s: float
    pitch_rad_s: float

    def as_tuple(self) -> tuple[float, float, float]:
        """(depth rate, roll rate, pitch rate)."""
        return (self.depth_m_s, self.roll_rad_s, self.pitch_rad_s)


@dataclass(frozen=True, slots=True)
class DepthProfile:
    """The depth set point the PID tracks on its way to the requested one.

    Attributes:
        depth_m: profiled set point, m.
        rate_m_s: its rate, m/s (positive descending).
    """

    depth_m: float
    rate_m_s: float


def profile_step(
    profile: DepthProfile, goal_m: float, dt_s: float, speed_max_m_s: float,
    accel_max_m_s2: float,
) -> DepthProfile:
    """Move the set point towards `goal_m` with limited speed and acceleration, braking so as
    to arrive at rest: a buoyancy vehicle cannot stop quickly (its pistons need seconds to
    reverse), so the target must not ask it to.

    Args:
        profile: the set point now.
        goal_m: the requested depth, m.
        dt_s: time step, s.
        speed_max_m_s: largest planned vertical speed, m/s.
        accel_max_m_s2: largest planned vertical acceleration, m/s^2.

    Returns:
        The set point dt_s later.
    """
    remaining = goal_m - profile.depth_m
    wanted = math.copysign(min(speed_max_m_s, math.sqrt(2.0 * accel_max_m_s2 * abs(remaining))),
                           remaining)
    change = accel_max_m_s2 * dt_s
    rate = profile.rate_m_s + max(-change, min(change, wanted - profile.rate_m_s))
    depth = profile.depth_m + rate * dt_s
    if (goal_m - depth) * remaining <= 0.0:
        return DepthProfile(goal_m, 0.0)
    return DepthProfile(depth, rate)


def slew_step(value: float, goal: float, dt_s: float, rate_max: float) -> tuple[float, float]:
    """Move `value` towards `goal` at no more than `rate_max` (units/s).

    Returns:
        The new value and its rate over the step (units/s).
    """
    step = max(-rate_max * dt_s, min(rate_max * dt_s, goal - value))
    return value + step, (step / dt_s if dt_s > 0.0 else 0.0)


@dataclass(frozen=True, slots=True)
class Limits:
    """Targets' and set points' limits (from the parameters named).

    Attributes:
        max_depth_m: MAX_DEPTH.
        angle_max_deg: ANGLE_MAX, the largest roll or pitch target, deg (and in rad).
        angle_max_rad: ANGLE_MAX in rad.
        depth_speed_max_m_s: DEPTH_SPEED_MAX, the depth profile's speed.
        depth_accel_max_m_s2: DEPTH_ACCEL_MAX, the depth profile's acceleration.
        angle_rate_max_rad_s: ANGLE_RATE_MAX, the attitude set points' slew rate.
    """

    max_depth_m: float
    angle_max_deg: float
    angle_max_rad: float
    depth_speed_max_m_s: float
    depth_accel_max_m_s2: float
    angle_rate_max_rad_s: float


class SetPoints:
    """The requested targets (`targets`) and the shaped set points the PIDs track."""

    def __init__(self) -> None:
        self.targets = Targets(0.0, 0.0, 0.0)
        self._profile = DepthProfile(0.0, 0.0)
        self._attitude = (0.0, 0.0)
        self._attitude_rate = (0.0, 0.0)

    @property
    def attitude_rad(self) -> tuple[float, float]:
        """The roll and pitch set points now, rad."""
        return self._attitude

    def current(self) -> Targets:
        """The set points the PIDs track this tick."""
        return Targets(self._profile.depth_m, *self._attitude)

    def planned_rates(self) -> AxisRates:
        """The set points' planned rates."""
        return AxisRates(self._profile.rate_m_s, *self._attitude_rate)

    def arrived(self) -> bool:
        """The set points have reached the targets."""
        return self.current() == self.targets

    def restart(self, estimate: Estimate, limits: Limits) -> None:
        """Set points on the measured depth (moving at its rate, within the profile's speed)
        and attitude, at rest: the PIDs take over without a jump."""
        speed_max = limits.depth_speed_max_m_s
        self._profile = DepthProfile(
            estimate.depth_m, max(-speed_max, min(speed_max, estimate.depth_rate_m_s))
        )
        self._attitude = (estimate.roll_rad, estimate.pitch_rad)
        self._attitude_rate = (0.0, 0.0)

    def advance(self, dt_s: float, limits: Limits) -> None:
        """Move the set points `dt_s` towards the targets."""
        self._profile = profile_step(
            self._profile, self.targets.depth_m, dt_s, limits.depth_speed_max_m_s,
            limits.depth_accel_max_m_s2,
        )
        rate_max = limits.angle_rate_max_rad_s
        roll, roll_rate = slew_step(self._attitude[0], self.targets.roll_rad, dt_s, rate_max)
        pitch, pitch_rate = slew_step(self._attitude[1], self.targets.pitch_rad, dt_s, rate_max)
        self._attitude = (roll, pitch)
        self._attitude_rate = (roll_rate, pitch_rate)


def measurement(estimate: Estimate) -> Measurement:
    """The estimate's depth, roll and pitch."""
    return Measurement(estimate.depth_m, estimate.roll_rad, estimate.pitch_rad)


def measured_rates(estimate: Estimate) -> AxisRates:
    """Depth rate and the Euler-angle rates of roll and pitch from the body rates (ZYX)."""
    p, q, r = estimate.rate_body_rad_s
    roll, pitch = estimate.roll_rad, estimate.pitch_rad
    roll_rate = p + math.tan(pitch) * (math.sin(roll) * q + math.cos(roll) * r)
    pitch_rate = math.cos(roll) * q - math.sin(roll) * r
    return AxisRates(estimate.depth_rate_m_s, roll_rate, pitch_rate)


def target_refusal(
    mode: Mode, limits: Limits, depth_m: float | None, roll_rad: float | None,
    pitch_rad: float | None,
) -> str | None:
    """Why live targets are refused in `mode` (None: they may be taken). All three are taken in
    GUIDED, the depth only in ALT_HOLD; depth within 0..MAX_DEPTH, angles within ANGLE_MAX."""
    if mode not in (Mode.GUIDED, Mode.ALT_HOLD):
        return f"targets need GUIDED or ALT_HOLD, not {mode.name}"
    if mode is Mode.ALT_HOLD and (roll_rad is not None or pitch_rad is not None):
        return "ALT_HOLD takes a depth target only; use GUIDED"
    max_depth_m = limits.max_depth_m
    if depth_m is not None and not 0.0 <= depth_m <= max_depth_m:
        return f"depth {depth_m} m outside 0..{max_depth_m:g} m"
    angle_max_deg = limits.angle_max_deg
    for name, angle in (("roll", roll_rad), ("pitch", pitch_rad)):
        if angle is not None and not abs(math.degrees(angle)) <= angle_max_deg:
            return f"{name} {angle} rad beyond ANGLE_MAX {angle_max_deg:g} deg"
    return None
