"""The mission executor's configuration, what it is given of the vehicle, and what it asks for.

`MissionConfig` (the MIS_* parameters: acceptances, the vertical speed limit, the yaw manoeuvre,
the end action), `Measured` (the estimator's state the executor judges items by) and
`MissionTargets` (what the controllers should hold now), and `shape_depth_reference`, which moves
the depth controller's reference one tick towards the mission's depth target at the mission's
vertical speed. The executor itself is `autopilot.core.mission`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from autopilot.core.yaw_manoeuvre import YawConfig


class EndAction(enum.IntEnum):
    """What the vehicle does when the mission is finished (parameter MIS_END_ACTION)."""

    HOLD_DEPTH = 0  # ALT_HOLD at the last depth target, level
    SURFACE = 1  # SURFACE mode: every piston out


@dataclass(frozen=True, slots=True)
class MissionConfig:
    """How items are judged complete and carried out.

    Attributes:
        depth_acceptance_m: a depth target is reached within this (m).
        attitude_acceptance_rad: roll and pitch count as reached within this (rad).
        yaw_acceptance_rad: a turn is done with less than this left (rad).
        max_vertical_speed_m_s: default vertical speed limit for depth changes (m/s); None
            for no limit.
        yaw_pitch_rad: pitch amplitude of a yaw manoeuvre (rad, at most 20 deg).
        yaw_roll_rad: roll amplitude of a yaw manoeuvre (rad, at most 20 deg).
        yaw_settle_s: each manoeuvre phase ends after this long within the acceptance (s).
        yaw_phase_timeout_s: each phase ends after this long regardless (s).
        yaw_gain: measured over predicted turn assumed before a turn's first manoeuvre has been
            measured (1: the no-twist kinematics; the SITL plant turns about 12 times more).
        end_action: what follows the last item.
    """

    depth_acceptance_m: float = 0.03
    attitude_acceptance_rad: float = math.radians(3.0)
    yaw_acceptance_rad: float = math.radians(5.0)
    max_vertical_speed_m_s: float | None = 0.05
    yaw_pitch_rad: float = math.radians(15.0)
    yaw_roll_rad: float = math.radians(12.0)
    yaw_settle_s: float = 3.0
    yaw_phase_timeout_s: float = 60.0
    yaw_gain: float = 1.0
    end_action: EndAction = EndAction.SURFACE

    def __post_init__(self) -> None:
        if not self.depth_acceptance_m > 0.0:
            raise ValueError(f"depth acceptance {self.depth_acceptance_m} m must be > 0")
        if self.max_vertical_speed_m_s is not None and not self.max_vertical_speed_m_s > 0.0:
            raise ValueError(f"vertical speed limit {self.max_vertical_speed_m_s} m/s must be "
                             f"> 0 (None for no limit)")
        _ = self.yaw  # YawConfig checks the yaw fields

    @property
    def yaw(self) -> YawConfig:
        """The yaw manoeuvre's configuration."""
        return YawConfig(
            pitch_rad=self.yaw_pitch_rad, roll_rad=self.yaw_roll_rad,
            attitude_acceptance_rad=self.attitude_acceptance_rad, settle_s=self.yaw_settle_s,
            phase_timeout_s=self.yaw_phase_timeout_s, acceptance_rad=self.yaw_acceptance_rad,
            initial_gain=self.yaw_gain,
        )


@dataclass(frozen=True, slots=True)
class Measured:
    """What the executor needs of the vehicle's state (the estimator's output).

    Attributes:
        depth_m: depth, positive down (m).
        roll_rad: roll (rad).
        pitch_rad: pitch (rad, positive nose up).
        yaw_rad: heading (rad, MAVLink yaw).
    """

    depth_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True, slots=True)
class MissionTargets:
    """What the controllers should hold now.

    Attributes:
        depth_m: depth target (m, positive down); None during a climb-rate leg.
        roll_rad: roll target (rad).
        pitch_rad: pitch target (rad).
        vertical_speed_m_s: during a climb-rate leg, the commanded vertical speed (m/s,
            positive descending); None otherwise.
        max_vertical_speed_m_s: how fast the depth reference may move towards `depth_m`
            (m/s, a magnitude); None for no limit.
    """

    depth_m: float | None
    roll_rad: float
    pitch_rad: float
    vertical_speed_m_s: float | None = None
    max_vertical_speed_m_s: float | None = None


def shape_depth_reference(reference_m: float, targets: MissionTargets, dt_s: float) -> float:
    """Move the depth controller's reference one tick towards the mission's targets.

    During a climb-rate leg the reference moves at the commanded vertical speed; otherwise it
    moves towards `targets.depth_m` no faster than `targets.max_vertical_speed_m_s` (at once
    when None). Never above the surface.

    Args:
        reference_m: the reference at the previous tick (m, positive down); start it at the
            measured depth when AUTO is entered.
        targets: this tick's mission targets.
        dt_s: time since the previous tick (s).

    Returns:
        The new reference (m).
    """
    if targets.depth_m is None:
        speed = targets.vertical_speed_m_s or 0.0
        return max(0.0, reference_m + speed * dt_s)
    if targets.max_vertical_speed_m_s is None:
        return max(0.0, targets.depth_m)
    step_m = targets.max_vertical_speed_m_s * dt_s
    return max(0.0, reference_m + max(-step_m, min(step_m, targets.depth_m - reference_m)))
