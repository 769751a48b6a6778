"""The mode's command when armed, and the closed-loop controller's state across ticks.

`mode_command` is what each mode commands: SURFACE and MANUAL open loop (`actuation`); the
closed-loop modes through the hover latch (`hover`: a closed latch keeps the pistons still) and
otherwise one `ClosedLoop.step`, STABILIZE's targets from the pilot's sticks (roll and pitch up to
ANGLE_MAX) and its buoyancy column straight from the pilot's z.

`ClosedLoop` holds the three PIDs' state, the controller kind it was built for (CTRL_TYPE) and
whether it must restart. A restart (every change into a closed-loop mode, every arm, a change of
CTRL_TYPE, a gap between frames longer than MAX_CONTROL_DT_S) puts the set points on the
measured state and initialises the PIDs from where the pistons are, so that control takes over
without a jump (bumpless transfer). The PIDs and the allocation themselves are
`autopilot.core.control`; the set points `autopilot.core.setpoints`.
"""

from __future__ import annotations

from autopilot.core.actuation import Actuation, Pilot
from autopilot.core.control import (
    ControllerState,
    ControlOutput,
    FloatArray,
    controller_bumpless,
    controller_step,
)
from autopilot.core.estimation import Estimate
from autopilot.core.hover import HoverLatch
from autopilot.core.modes import TRAITS
from autopilot.core.params import ControllerType
from autopilot.core.setpoints import SetPoints, Targets, measured_rates, measurement
from autopilot.core.settings import Settings
from autopilot.core.state import Mode

MAX_CONTROL_DT_S = 0.5  # a longer gap between frames restarts the controller


class ClosedLoop:
    """The PIDs' state and when it must be rebuilt."""

    def __init__(self) -> None:
        self._state = ControllerState()
        self._kind: ControllerType | None = None
        self._restart = True

    def restart(self) -> None:
        """Rebuild the state (bumpless) at the next step."""
        self._restart = True

    def select(self, kind: ControllerType) -> None:
        """The controller kind this tick uses; a change restarts the controller."""
        if kind is not self._kind:
            self._kind = kind
            self._restart = True

    def step(
        self,
        settings: Settings,
        estimate: Estimate,
        dt_s: float,
        set_points: SetPoints,
        actuation: Actuation,
        depth_override_mm: float | None,
    ) -> ControlOutput:
        """One closed-loop tick: shape the set points, then the PIDs and the allocation.

        Args:
            settings: this tick's settings (the kind is `select`ed from them first).
            estimate: this tick's estimate.
            dt_s: time since the last frame, s.
            set_points: the targets and set points (advanced here).
            actuation: the allocation, the feed-forward and where the pistons are.
            depth_override_mm: STABILIZE: the pilot's buoyancy column in place of the depth PID.

        Returns:
            The controller's output (its stroke is the wanted command).
        """
        kind = settings.controller
        rho = settings.water_density_kg_m3
        allocation = actuation.allocation(rho)
        measured = measurement(estimate)
        if self._restart:
            set_points.restart(estimate, settings.limits)
        else:
            set_points.advance(dt_s, settings.limits)
        feed_forward = actuation.feed_forward(rho, set_points.attitude_rad)
        rates = measured_rates(estimate)
        planned = set_points.planned_rates()
        if self._restart:
            self._state = controller_bumpless(
                kind, allocation, gains=settings.gains, targets=set_points.current(),
                measured=measured, feed_forward=feed_forward,
                stroke_mm=actuation.known_mm(estimate, rho), measured_rates=rates,
                target_rates=planned,
            )
            self._restart = False
        output, self._state = controller_step(
            kind, allocation, gains=settings.gains, weights=settings.weights, state=self._state,
            targets=set_points.current(), measured=measured, feed_forward=feed_forward, dt_s=dt_s,
            depth_override_mm=depth_override_mm, measured_rates=rates, target_rates=planned,
        )
        return output


def mode_command(
    mode: Mode, pilot: Pilot, settings: Settings, estimate: Estimate, dt_s: float, *,
    set_points: SetPoints, hover: HoverLatch, control: ClosedLoop, actuation: Actuation,
) -> tuple[FloatArray, ControlOutput | None]:
    """The stroke an armed `mode` wants this tick, and the controller's output when it ran.

    Args:
        mode: the mode.
        pilot: the pilot's sticks.
        settings: this tick's settings.
        estimate: this tick's estimate.
        dt_s: time since the last frame, s.
        set_points: the targets (STABILIZE sets them from the sticks) and the set points.
        hover: the hover latch.
        control: the closed-loop controller.
        actuation: the actuation path.
    """
    rho = settings.water_density_kg_m3
    if mode is Mode.SURFACE:
        return actuation.surface_mm(), None
    if mode is Mode.MANUAL:
        return actuation.manual_mm(pilot, rho), None
    if mode is Mode.STABILIZE:
        x, y, _, _ = pilot
        angle_max_rad = settings.limits.angle_max_rad
        set_points.targets = Targets(estimate.depth_m, y * angle_max_rad, -x * angle_max_rad)
    control.select(settings.controller)
    targets = set_points.targets
    sent_mm = actuation.sent_mm
    if hover.holds(estimate, targets, settings.hover) and sent_mm is not None:
        return sent_mm, None
    override = actuation.pilot_buoyancy_mm(pilot) if mode is Mode.STABILIZE else None
    output = control.step(settings, estimate, dt_s, set_points, actuation, override)
    hover.consider(estimate, targets, set_points.arrived(), TRAITS[mode].hovers, settings.hover)
    return output.stroke_mm, output
