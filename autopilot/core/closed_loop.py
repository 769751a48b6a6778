"""The mode's command when armed, and the closed-loop controller's state across ticks.

`mode_command` is what each mode commands: SURFACE and MANUAL open loop (`actuation`); the
closed-loop modes through the hover latch (`hover`: a closed latch keeps the pistons still) and
otherwise one `ClosedLoop.step`, STABILIZE's targets from the pilot's sticks (roll and pitch up to
ANGLE_MAX) and its buoyancy column straight from the pilot's z.

`ClosedLoop` holds the three PIDs' state, CTRL_TYPE 2's depth state (`autopilot.core.heave`: with
CTRL_TYPE 2 the depth column of ALT_HOLD, GUIDED and AUTO comes from there, towards the mode's
depth target or, in AUTO, the mission's goal; at a steady hold the quiet hold takes its observer
over and hands it back when the hold ends, `heave.heave_resume`), the controller kind it
was built for (CTRL_TYPE) and whether it must restart. A restart (every change into a closed-loop
mode, every arm, a change of CTRL_TYPE, a gap between frames longer than MAX_CONTROL_DT_S) puts the
set points on the measured state and initialises the PIDs from where the pistons are, so that
control takes over without a jump (bumpless transfer). The PIDs and the allocation themselves are
`autopilot.core.control`; the set points `autopilot.core.setpoints`. With CTRL_TYPE 2 the command
shares the pistons' speed between depth and attitude at the surface
(`autopilot.core.rate_allocation`), and under the water the roll and pitch integrators wait for
the pistons to deliver what they asked for (TRAVEL_MARGIN_MM).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from autopilot.core.actuation import Actuation, Pilot
from autopilot.core.control import (
    Allocation,
    ControllerState,
    ControlOutput,
    FloatArray,
    blocked_axes,
    controller_bumpless,
    controller_step,
)
from autopilot.core.estimation import Estimate
from autopilot.core.heave import (
    SURFACED_ABOVE_M,
    DepthGoal,
    HeaveState,
    HeaveTerms,
    ObserverState,
    heave_model,
    heave_resume,
    heave_start,
    heave_step,
)
from autopilot.core.hover import HoverLatch
from autopilot.core.modes import TRAITS
from autopilot.core.params import ControllerType
from autopilot.core.rate_allocation import piston_speed, shared_command
from autopilot.core.setpoints import SetPoints, Targets, measured_rates, measurement
from autopilot.core.settings import Settings
from autopilot.core.state import Mode
from autopilot.model.vehicle import VehicleModel

MAX_CONTROL_DT_S = 0.5  # a longer gap between frames restarts the controller
TRAVEL_MARGIN_MM = 1.0
"""Under the water CTRL_TYPE 2's roll and pitch integrators hold while the pistons are further
than this (mm of the axis' column) from delivering the moment wanted."""


class ClosedLoop:
    """The PIDs' state, CTRL_TYPE 2's depth state, and when they must be rebuilt."""

    def __init__(self, vehicle: VehicleModel) -> None:
        self._vehicle = vehicle
        self._state = ControllerState()
        self._kind: ControllerType | None = None
        self._restart = True
        self._heave: HeaveState | None = None
        self._resume: ObserverState | None = None
        self.heave_terms: HeaveTerms | None = None
        """CTRL_TYPE 2's last depth command and its parts (None when it did not run)."""

    @property
    def vehicle(self) -> VehicleModel:
        """The vehicle model it controls."""
        return self._vehicle

    @property
    def heave_observer(self) -> ObserverState | None:
        """CTRL_TYPE 2's observer of depth, speed and buoyancy offset (None when not running)."""
        return None if self._heave is None else self._heave.observer

    def restart(self, observer: ObserverState | None = None) -> None:
        """Rebuild the state (bumpless) at the next step; CTRL_TYPE 2's from `observer` (the
        quiet hold's estimate, with the buoyancy offset it learnt) when given, else from the
        measurements."""
        self._restart = True
        self._heave = None
        self._resume = observer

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
        depth_goal: DepthGoal | None = None,
    ) -> ControlOutput:
        """One closed-loop tick: shape the set points, then the PIDs and the allocation.

        Args:
            settings: this tick's settings (the kind is `select`ed from them first).
            estimate: this tick's estimate.
            dt_s: time since the last frame, s.
            set_points: the targets and set points (advanced here).
            actuation: the allocation, the feed-forward and where the pistons are.
            depth_override_mm: STABILIZE: the pilot's buoyancy column in place of the depth PID.
            depth_goal: CTRL_TYPE 2 in a mode with a depth target: the depth column comes from
                `autopilot.core.heave` towards this goal in place of the depth PID.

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
        self.heave_terms = None
        if depth_goal is not None:
            depth_override_mm = self._heave_column(settings, estimate, dt_s, depth_goal,
                                                   actuation)
        output, self._state = controller_step(
            kind, allocation, gains=settings.gains, weights=settings.weights, state=self._state,
            targets=set_points.current(), measured=measured, feed_forward=feed_forward, dt_s=dt_s,
            depth_override_mm=depth_override_mm, measured_rates=rates, target_rates=planned,
        )
        if self.heave_terms is not None:
            output = dataclasses.replace(output, heave=self.heave_terms)
        if kind is ControllerType.CASCADE:
            if _submerged(estimate):
                self._hold_integrators_while_travelling(estimate, rho, allocation, actuation,
                                                        output)
            else:
                output = self._share_speed(settings, estimate, dt_s, allocation, actuation,
                                           output)
        return output

    def _share_speed(self, settings: Settings, estimate: Estimate, dt_s: float,
                     allocation: Allocation, actuation: Actuation,
                     output: ControlOutput) -> ControlOutput:
        """CTRL_TYPE 2 at the surface: the command moved at the pistons' speed, shared between
        depth and attitude (`autopilot.core.rate_allocation`); the PIDs' anti-windup from what
        it delivers."""
        previous = actuation.sent_mm
        if previous is None:
            return output
        rho = settings.water_density_kg_m3
        command = shared_command(
            previous, actuation.known_mm(estimate, rho), output.stroke_mm, allocation.mixer[:, 0],
            piston_speed(self._vehicle, rho, estimate.depth_m), settings.heave.attitude_share,
            dt_s, actuation.lower_mm, actuation.upper_mm)
        achieved = allocation.wrench(command)
        blocked = blocked_axes(output.wrench_wanted.tolist(), achieved.tolist(),
                               allocation.authority_list)
        self._state = dataclasses.replace(self._state, blocked=blocked)
        return dataclasses.replace(output, stroke_mm=command, wrench_achieved=achieved,
                                   blocked=blocked)

    def _hold_integrators_while_travelling(self, estimate: Estimate, rho: float,
                                           allocation: Allocation, actuation: Actuation,
                                           output: ControlOutput) -> None:
        """CTRL_TYPE 2 under the water: roll and pitch do not integrate towards a moment the
        pistons have not delivered yet (anti-windup on the pistons' speed). The RC boards run
        each piston at full speed to its target, so while the depth drives all four the
        differential arrives late, and an integrator that grew meanwhile would deliver it twice."""
        delivered = allocation.wrench(actuation.known_mm(estimate, rho))
        lagging = blocked_axes(output.wrench_wanted.tolist(), delivered.tolist(),
                               allocation.authority_list, TRAVEL_MARGIN_MM)
        roll, pitch = (b or lag for b, lag in zip(self._state.blocked[1:], lagging[1:],
                                                  strict=True))
        self._state = dataclasses.replace(self._state,
                                          blocked=(self._state.blocked[0], roll, pitch))

    def _heave_column(self, settings: Settings, estimate: Estimate, dt_s: float,
                      goal: DepthGoal, actuation: Actuation) -> float:
        """CTRL_TYPE 2: the depth column (mm) from `autopilot.core.heave`."""
        rho = settings.water_density_kg_m3
        allocation = actuation.allocation(rho)
        model = heave_model(self._vehicle, float(allocation.authority[0]), rho, estimate.depth_m)
        force_n = float(allocation.wrench(actuation.known_mm(estimate, rho))[0])
        if self._heave is None:  # starts from this tick's state: nothing to advance
            if self._resume is not None:
                self._heave = heave_resume(model, self._resume, force_n)
            else:
                self._heave = heave_start(model, estimate.depth_m, estimate.depth_rate_m_s,
                                          force_n)
            self._resume = None
            dt_s = 0.0
        lower, upper = float(np.max(actuation.lower_mm)), float(np.min(actuation.upper_mm))
        neutral_mm = (float(np.mean(allocation.trim_mm))
                      + self._heave.observer.offset_n / model.authority_n_mm)
        room_mm = max(min(neutral_mm - lower, upper - neutral_mm), 1.0)
        self.heave_terms, self._heave = heave_step(
            model, settings.heave, self._heave, goal, estimate.depth_m, force_n, room_mm,
            upper - lower, dt_s, submerged=_submerged(estimate), rate_m_s=estimate.depth_rate_m_s,
        )
        return self.heave_terms.column_mm


BOOTED_UNDER_PA = 101325.0 + 2000.0
"""A depth zero (the pressure at boot) above a standard atmosphere by more than 20 cm of water
means the vehicle booted under water (the SITL can start it there): its zero is no surface."""


def _submerged(estimate: Estimate) -> bool:
    """Whether CTRL_TYPE 2 may trust its heave model: deeper than SURFACED_ABOVE_M below the
    zero, or a zero that is not the surface."""
    return (estimate.depth_m > SURFACED_ABOVE_M
            or estimate.surface_pressure_pa > BOOTED_UNDER_PA)


def _observe(settings: Settings, estimate: Estimate, dt_s: float, hover: HoverLatch,
             control: ClosedLoop, actuation: Actuation) -> None:
    """The quiet hold's observer, on every tick of a mode that hovers."""
    rho = settings.water_density_kg_m3
    allocation = actuation.allocation(rho)
    model = heave_model(control.vehicle, float(allocation.authority[0]), rho, estimate.depth_m)
    force_n = float(allocation.wrench(actuation.known_mm(estimate, rho))[0])
    hover.quiet.observe(model, estimate.depth_m, estimate.depth_rate_m_s, force_n, dt_s)


def _quiet_hold(settings: Settings, estimate: Estimate, targets: Targets, hover: HoverLatch,
                actuation: Actuation, sent_mm: FloatArray) -> FloatArray:
    """A closed hover latch: the strokes last sent, moved by the quiet hold's step if it makes
    one this tick (along the mixer's depth column)."""
    if not settings.quiet_hold.enabled:
        return sent_mm
    allocation = actuation.allocation(settings.water_density_kg_m3)
    moves = hover.quiet.step(settings.quiet_hold, allocation.mixer[:, 0], targets.depth_m,
                             settings.hover.depth_m, estimate.t_s)
    if not np.any(moves):
        return sent_mm
    moved: FloatArray = np.clip(sent_mm + moves, actuation.lower_mm, actuation.upper_mm)
    return moved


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
    hovers = TRAITS[mode].hovers
    cascade = settings.controller is ControllerType.CASCADE and TRAITS[mode].depth_target
    held = hover.hovering
    if hovers and settings.quiet_hold.enabled and (held or not cascade):
        observer = control.heave_observer
        if cascade and not hover.quiet.begun and observer is not None:
            hover.quiet.take_over(observer)  # CTRL_TYPE 2's estimate goes on in the hold
        _observe(settings, estimate, dt_s, hover, control, actuation)
    stepped = hover.quiet.stepped
    if hover.holds(estimate, targets, settings.hover) and sent_mm is not None:
        return _quiet_hold(settings, estimate, targets, hover, actuation, sent_mm), None
    if cascade and held:  # the hold ended: CTRL_TYPE 2 takes over from its estimate
        control.restart(hover.quiet.observer if settings.quiet_hold.enabled else None)
    elif stepped:  # the quiet hold moved the pistons: take over from where they are
        control.restart()
    override = actuation.pilot_buoyancy_mm(pilot) if mode is Mode.STABILIZE else None
    goal = None
    if cascade:
        goal = set_points.goal if mode is Mode.AUTO else None
        goal = DepthGoal(targets.depth_m) if goal is None else goal
    output = control.step(settings, estimate, dt_s, set_points, actuation, override, goal)
    hover.consider(estimate, targets, set_points.arrived(), hovers, settings.hover)
    return output.stroke_mm, output
