"""The depth controller built for the actuator (CTRL_TYPE 2): plan, observe, command buoyancy.

ReefGlider changes depth only through its net buoyancy, and its buoyancy changes only as fast as
the pistons move: the heave axis is a third-order system whose input, the buoyancy rate, is
bounded (four P16s at 4.8 mm/s make about 0.48 N/s). The paper's PIDs (and the wrench PIDs)
reach a new depth in 16 s behind a fixed speed and acceleration profile; the minimum time the
pistons allow is about 10 s for the paper's 0.41 m step (`reefglider-bound`). This controller
has three pure pieces:

1. `reference_step`: a jerk-limited reference (depth, speed, acceleration) that moves to the
   goal as fast as a triple integrator with limits J, A, V allows, online (it re-decides every
   tick, so a moved goal or a climb-rate leg is simply followed; the leg's rate is fed forward).
   `limits_for` sizes J, A and V from the vehicle: the buoyancy the reference asks for,
   M a + D(w), must change no faster than the pistons can (a share HV_MARGIN of their speed,
   the rest left to feedback) and stay within the stroke either side of the neutral stroke.
2. `observer_step`: a Luenberger observer of depth, vertical speed and the buoyancy offset d
   (what the model gets wrong: a heavier payload, a wrong neutral stroke), driven by the
   measured piston positions, so d never winds up when the pistons are slow or at an end.
3. `heave_command`: the buoyancy the reference needs (feed-forward M a_r + D(w_r)), minus the
   observed offset, plus state feedback on the observer's depth and speed errors, as mm of the
   depth mixer column (the wrench allocation turns it into the four strokes with roll and pitch).

Units: depth positive down (m), forces positive down (N). The heave model (inertia with added
mass, drag) is the vehicle file's [heave] table; the buoyancy per mm is the allocation's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.core.mission_types import MissionTargets
from autopilot.model.mass import total_mass_kg
from autopilot.model.piston_power import speed_mm_s, water_load_n
from autopilot.model.vehicle import VehicleModel


@dataclass(frozen=True, slots=True)
class HeaveModel:
    """What the controller knows of the heave axis.

    Attributes:
        mass_kg: heave inertia, rigid body plus added mass (kg).
        linear_n_s_m: linear heave damping (N s/m).
        quadratic_kg_m: quadratic heave drag (kg/m).
        authority_n_mm: downward force per mm of the depth mixer column (N/mm).
        rate_mm_s: the pistons' speed (mm/s) the plan may use in full (before HV_MARGIN).
    """

    mass_kg: float
    linear_n_s_m: float
    quadratic_kg_m: float
    authority_n_mm: float
    rate_mm_s: float

    def drag_n(self, w_m_s: float) -> float:
        """Heave drag (N), opposing w."""
        return self.linear_n_s_m * w_m_s + self.quadratic_kg_m * w_m_s * abs(w_m_s)

    def drag_slope(self, w_m_s: float) -> float:
        """dD/dw (N s/m)."""
        return self.linear_n_s_m + 2.0 * self.quadratic_kg_m * abs(w_m_s)


def extending_speed_mm_s(vehicle: VehicleModel, rho_kg_m3: float, depth_m: float) -> float:
    """The pistons' speed extending against the water's load at this depth, as the vehicle file
    has it (mm/s, at least 0.1)."""
    load_n = water_load_n(vehicle.pistons[0], rho_kg_m3, depth_m)
    return max(speed_mm_s(vehicle.actuator, load_n, extending=True), 0.1)


def heave_model(vehicle: VehicleModel, authority_n_mm: float, rho_kg_m3: float,
                depth_m: float) -> HeaveModel:
    """The heave axis from the vehicle file: the parts' mass plus [heave]'s added mass and
    drag, the allocation's buoyancy per mm, and the pistons' speed against the water's load
    at this depth (extending, the slower way; retracting runs at the no-load speed)."""
    speed = extending_speed_mm_s(vehicle, rho_kg_m3, depth_m)
    heave = vehicle.heave
    return HeaveModel(total_mass_kg(vehicle) + heave.added_mass_kg, heave.linear_n_s_m,
                      heave.quadratic_kg_m, authority_n_mm, speed)


@dataclass(frozen=True, slots=True)
class DepthGoal:
    """Where the depth controller is going: a depth (m), the rate it moves at (a ramp with no
    end, m/s; 0 for a fixed depth) and a speed not to exceed on the way (m/s; None: the
    vehicle's own)."""

    depth_m: float
    rate_m_s: float = 0.0
    speed_cap_m_s: float | None = None


def mission_goal(targets: MissionTargets, reference_before_m: float, reference_m: float,
                 dt_s: float, max_depth_m: float) -> DepthGoal:
    """The goal of one AUTO tick, with what the mission knows ahead: a depth change goes
    straight to its target at most at its speed (MIS_VSPD_MAX), a climb-rate leg to where its
    rate takes it by its end (the bottom or top of a sawtooth leg) at the leg's rate, arriving
    there at rest; a ramp with no known end is followed, its rate fed forward.

    Args:
        targets: the executor's targets this tick.
        reference_before_m: the shaped depth reference before this tick (m).
        reference_m: the shaped depth reference after this tick (m).
        dt_s: tick (s).
        max_depth_m: MAX_DEPTH (m).
    """
    if targets.leg_end_m is not None and targets.vertical_speed_m_s is not None:
        return DepthGoal(min(max_depth_m, targets.leg_end_m), 0.0,
                         abs(targets.vertical_speed_m_s))
    if targets.depth_m is None:
        rate = (reference_m - reference_before_m) / dt_s if dt_s > 0.0 else 0.0
        return DepthGoal(reference_m, rate)
    return DepthGoal(min(max_depth_m, targets.depth_m), 0.0, targets.max_vertical_speed_m_s)


@dataclass(frozen=True, slots=True)
class Limits:
    """The reference's limits: jerk (m/s^3), acceleration (m/s^2), speed (m/s)."""

    jerk: float
    accel: float
    speed: float


def limits_for(model: HeaveModel, margin: float, room_mm: float,
               speed_cap_m_s: float | None = None) -> Limits:
    """Size the reference from the vehicle so that the buoyancy it needs is deliverable.

    The buoyancy rate the reference asks for is M j + D'(w) a. Its two terms peak at different
    times (jerk at the start of each acceleration phase, D'(w) a near the speed peak), so each may
    take most of the budget R = margin x authority x piston speed: M J = 0.6 R, and the speed V
    with A = sqrt(J V) (a triangular acceleration, the shape of the minimum-time move) such that
    D'(V) A = 0.6 R. The buoyancy itself, M A + D(V), must stay within the stroke room either
    side of neutral; V shrinks until it does.

    Args:
        model: the heave model.
        margin: share of the piston speed the reference may use (0..1).
        room_mm: the smaller stroke room either side of the neutral stroke (mm of the column).
        speed_cap_m_s: a lower speed limit to respect (MIS_VSPD_MAX in a mission), or None.

    Returns:
        The limits.
    """
    rate_n_s = margin * model.authority_n_mm * model.rate_mm_s
    jerk = 0.6 * rate_n_s / model.mass_kg
    room_n = max(margin * model.authority_n_mm * room_mm, 1e-3)
    speed = 1.0
    for _ in range(60):  # bisection on V: both conditions fall with V
        accel = math.sqrt(jerk * speed)
        rate_ok = model.drag_slope(speed) * accel <= 0.6 * rate_n_s
        room_ok = model.mass_kg * accel + model.drag_n(speed) <= room_n
        if rate_ok and room_ok:
            break
        speed *= 0.9
    if speed_cap_m_s is not None:
        speed = min(speed, speed_cap_m_s)
    return Limits(jerk, math.sqrt(jerk * speed), speed)


SURFACED_ABOVE_M = 0.02
"""Shallower than this (m below the depth zero, where the vehicle floats) the vehicle counts as
at the surface: partly out of the water, where the heave model does not hold."""

SINKING_BELOW_M = 0.01
"""Deeper than this (m) below where it floats the floating vehicle has started to sink: the
strokes are past neutral (the default vehicle floats with only its foam's top out, so its
floating depth hardly changes until then; 1 cm is five times the filtered depth's noise).
Measured from where it floats (`FLOAT_TIME_S`), not from the depth zero: the zero is fitted to
the Bar30's first half second at boot (a few mm off), and where the vehicle floats changes as
the strokes go in."""

FLOAT_TIME_S = 5.0
"""Time constant (s) of the filtered depth the floating vehicle sits at while it waits to sink,
from which SINKING_BELOW_M is measured: slow against the noise, fast against the float's own
change as the strokes go in."""

DESCENT_TIMEOUT_S = 3.0
"""A descent that has not taken the vehicle below SURFACED_ABOVE_M this long (s) after it
seemed to start was none (a noisy reading, or neutral further in than the sinking showed): the
controller goes back to getting heavier, from where it floats now. A real one takes well under
a second (about 20 mm/s at 1 cm)."""

SURFACE_LEAD_MM = 5.0
"""Getting heavier at the surface, the depth column asked for is this far (mm) beyond where the
strokes are rather than at the stroke's end: the pistons run at full speed all the same (the
command moves at their speed, `autopilot.core.rate_allocation`), and the allocation keeps the
differential roll and pitch ask for, which strokes clamped at their end would lose. The
floating attitude is the plant's trim moment against its righting moment much as it is
submerged (the default vehicle floats with a few mm of foam out), and the pistons' differential
moves it as it does submerged: 1.1 degree per mm of the pitch column."""

CAPTURE = (0.003, 0.003, 0.005)
"""Within this of the goal in depth (m), speed (m/s) and acceleration (m/s^2) the reference
lands on it: a jump of at most 3 mm, which the feedback turns into 0.2 mm of stroke, ends the
bang-bang's limit cycle about the goal."""


@dataclass(frozen=True, slots=True)
class Reference:
    """The planned depth (m), speed (m/s, positive down) and acceleration (m/s^2)."""

    depth_m: float
    rate_m_s: float
    accel_m_s2: float


def reference_step(ref: Reference, goal_m: float, goal_rate_m_s: float, limits: Limits,
                   dt_s: float) -> Reference:
    """Advance the reference one tick towards a goal moving at `goal_rate_m_s`.

    Bang-bang in jerk, decided every tick from where the fastest stop (of the speed relative to
    the goal) would end: short of the goal, drive the speed towards the largest allowed towards
    it; at or past it, towards the largest away from it, which brakes (and, on the switching
    curve, slides along the fastest stop). At this tick rate the chatter this
    leaves at a switch is J dt in acceleration (about 0.2 mm/s^2 for the default vehicle), far
    below what the pistons resolve; near the goal the reference lands on it (`CAPTURE`).

    Args:
        ref: the reference now.
        goal_m: where it should come to rest relative to the moving goal (m).
        goal_rate_m_s: the goal's own rate (a climb-rate leg's speed; 0 for a fixed goal).
        limits: jerk, acceleration and speed limits.
        dt_s: tick (s); 0 returns `ref`.

    Returns:
        The reference dt_s later.
    """
    if dt_s <= 0.0:
        return ref
    error = goal_m - ref.depth_m
    relative = ref.rate_m_s - goal_rate_m_s
    a = ref.accel_m_s2
    if abs(error) < CAPTURE[0] and abs(relative) < CAPTURE[1] and abs(a) < CAPTURE[2]:
        return Reference(goal_m, goal_rate_m_s, 0.0)
    remaining = error - _stopping_distance(relative, a, limits)
    wanted = math.copysign(limits.speed, remaining) - goal_rate_m_s
    jerk = _speed_jerk(relative, a, wanted, limits)
    bound = max(limits.accel, abs(a) - limits.jerk * dt_s)  # above A (a start): back at J
    a_new = max(-bound, min(bound, a + jerk * dt_s))
    rate = ref.rate_m_s + 0.5 * (a + a_new) * dt_s
    depth = ref.depth_m + 0.5 * (ref.rate_m_s + rate) * dt_s
    return Reference(depth, rate, a_new)


def _stop_profile(v: float, a: float, limits: Limits) -> list[tuple[float, float]]:
    """(jerk, duration) segments that bring speed v and acceleration a to rest fastest."""
    j, a_max = limits.jerk, limits.accel
    coast = v + a * abs(a) / (2.0 * j)  # the speed left if a went to 0 right now
    if coast == 0.0:
        return [(-math.copysign(j, a), abs(a) / j)] if a != 0.0 else []
    s = math.copysign(1.0, coast)  # brake with acceleration -s
    # a: from a0 to -s*peak at rate j, then back to 0; solve the peak for a zero final speed
    peak = math.sqrt(max((a * a / 2.0 + s * j * v), 0.0))
    if peak <= a_max:
        return [(-s * j, (s * a + peak) / j), (s * j, peak / j)]
    hold = max((s * v + (a * a - 2.0 * a_max * a_max) / (2.0 * j)) / a_max, 0.0)
    return [(-s * j, (s * a + a_max) / j), (0.0, hold), (s * j, a_max / j)]


def _stopping_distance(v: float, a: float, limits: Limits) -> float:
    """How far the reference moves (relative to the goal) while stopping as fast as it can."""
    distance = 0.0
    for jerk, duration in _stop_profile(v, a, limits):
        distance += v * duration + a * duration ** 2 / 2.0 + jerk * duration ** 3 / 6.0
        v += a * duration + jerk * duration ** 2 / 2.0
        a += jerk * duration
    return distance


def _speed_jerk(v: float, a: float, wanted: float, limits: Limits) -> float:
    """Jerk that drives the speed towards `wanted` with acceleration brought to 0 on arrival."""
    coast = v + a * abs(a) / (2.0 * limits.jerk)
    if abs(coast - wanted) < 1e-12:
        return -math.copysign(limits.jerk, a) if abs(a) > 1e-12 else 0.0
    return math.copysign(limits.jerk, wanted - coast)


@dataclass(frozen=True, slots=True)
class ObserverState:
    """The observer's depth (m), vertical speed (m/s) and buoyancy offset (N, down)."""

    depth_m: float
    rate_m_s: float
    offset_n: float


def observer_step(model: HeaveModel, state: ObserverState, depth_m: float, force_n: float,
                  bandwidth_rad_s: float, dt_s: float, learn: bool = True) -> ObserverState:
    """One tick of the depth, speed and buoyancy-offset observer.

    Predict with the heave model and the buoyancy of the measured strokes, then correct with the
    measured depth; gains place the error dynamics' three poles at -bandwidth.

    Args:
        model: the heave model.
        state: the previous estimate.
        depth_m: measured depth (m).
        force_n: the model's net downward force at the measured strokes (N).
        bandwidth_rad_s: observer bandwidth (rad/s).
        dt_s: tick (s).
        learn: update the offset (False at the surface, where the model does not hold).

    Returns:
        The new estimate.
    """
    if dt_s <= 0.0:
        return state
    w = bandwidth_rad_s
    accel = (force_n + state.offset_n - model.drag_n(state.rate_m_s)) / model.mass_kg
    depth = state.depth_m + state.rate_m_s * dt_s + 0.5 * accel * dt_s * dt_s
    rate = state.rate_m_s + accel * dt_s
    innovation = depth_m - depth
    offset = state.offset_n + (model.mass_kg * w ** 3 * dt_s * innovation if learn else 0.0)
    return ObserverState(depth + 3.0 * w * dt_s * innovation,
                         rate + 3.0 * w * w * dt_s * innovation, offset)


@dataclass(frozen=True, slots=True)
class HeaveTerms:
    """One tick's command and its parts (N, down).

    Attributes:
        feed_forward_n: M a_r + D(w_r).
        feedback_n: M (wc^2 depth error + 2 wc speed error).
        offset_n: the observed buoyancy offset, cancelled.
        column_mm: the command as mm of the depth mixer column.
        reference_m: the reference depth this tick (m).
        reference_rate_m_s: its rate (m/s, positive down).
    """

    feed_forward_n: float
    feedback_n: float
    offset_n: float
    column_mm: float
    reference_m: float = math.nan
    reference_rate_m_s: float = math.nan


def heave_command(model: HeaveModel, ref: Reference, observed: ObserverState,
                  bandwidth_rad_s: float, limit_mm: float) -> HeaveTerms:
    """The depth column for one tick: feed-forward, observed offset and state feedback.

    Args:
        model: the heave model.
        ref: the reference this tick.
        observed: the observer's estimate.
        bandwidth_rad_s: closed-loop bandwidth of the feedback (rad/s), critically damped.
        limit_mm: the column is clamped to +-this (mm).

    Returns:
        The terms.
    """
    w = bandwidth_rad_s
    feed_forward = model.mass_kg * ref.accel_m_s2 + model.drag_n(ref.rate_m_s)
    feedback = model.mass_kg * (w * w * (ref.depth_m - observed.depth_m)
                                + 2.0 * w * (ref.rate_m_s - observed.rate_m_s))
    column = (feed_forward + feedback - observed.offset_n) / model.authority_n_mm
    return HeaveTerms(feed_forward, feedback, observed.offset_n,
                      max(-limit_mm, min(limit_mm, column)), ref.depth_m, ref.rate_m_s)


@dataclass(frozen=True, slots=True)
class HeaveSettings:
    """The parameters of the controller (HV_*).

    Attributes:
        margin: share of the piston speed the reference may use (HV_MARGIN).
        observer_rad_s: observer bandwidth (HV_OBS_BW).
        feedback_rad_s: feedback bandwidth (HV_BW).
        attitude_share: the least share of the piston speed roll and pitch get at the surface
            while the depth wants all of it (HV_ATT_SHARE, `autopilot.core.rate_allocation`).
    """

    margin: float
    observer_rad_s: float
    feedback_rad_s: float
    attitude_share: float = 0.05


@dataclass(frozen=True, slots=True)
class Descent:
    """Leaving the surface: once the vehicle starts to sink, the strokes go back to where they
    passed neutral and stay there while it sinks on.

    Attributes:
        column_mm: the depth column held (mm), the neutral strokes as the sinking shows them.
        elapsed_s: time since it started to sink (s).
    """

    column_mm: float
    elapsed_s: float


@dataclass(frozen=True, slots=True)
class HeaveState:
    """The controller's state between ticks: its reference, its observer, and whether it is
    waiting at the surface to sink (`at_surface`; `descent` once it has started to; `float_m`
    the filtered depth it floats at meanwhile)."""

    reference: Reference
    observer: ObserverState
    at_surface: bool = False
    descent: Descent | None = None
    float_m: float | None = None


def heave_start(model: HeaveModel, depth_m: float, rate_m_s: float, force_n: float
                ) -> HeaveState:
    """The state from which control continues without a jump: reference and observer where the
    vehicle is, moving as it moves and not accelerating, so that the buoyancy offset is what
    balances the model's force at the present strokes against the drag. The first command is
    then those strokes, and the observer corrects the offset if the vehicle was accelerating.

    Args:
        model: the heave model.
        depth_m: measured depth (m).
        rate_m_s: measured vertical speed (m/s).
        force_n: the model's net downward force at the present strokes (N).
    """
    return HeaveState(Reference(depth_m, rate_m_s, 0.0),
                      ObserverState(depth_m, rate_m_s, model.drag_n(rate_m_s) - force_n))


def heave_resume(model: HeaveModel, observer: ObserverState, force_n: float) -> HeaveState:
    """The state from which control continues, without a jump, from an estimate the quiet hold
    kept meanwhile (the same observer, `autopilot.core.quiet_hold`): the reference where the
    vehicle is, moving and accelerating as the estimate says, so that the first command is the
    present strokes and the buoyancy offset learnt over the hold is kept.

    Args:
        model: the heave model.
        observer: the estimate (depth, speed, buoyancy offset).
        force_n: the model's net downward force at the present strokes (N).
    """
    accel = (force_n + observer.offset_n - model.drag_n(observer.rate_m_s)) / model.mass_kg
    return HeaveState(Reference(observer.depth_m, observer.rate_m_s, accel), observer)


def _neutral_column_mm(model: HeaveModel, sunk_m: float, force_n: float) -> float:
    """Where the strokes passed neutral, from how far the vehicle has sunk since, `sunk_m`
    below where it floated (mm of the depth column): retracting at full speed, the net force
    grew at R = authority x speed from that moment, so (drag negligible) it sank
    z = R t^3 / (6 M) in t, during which the column grew by speed x t."""
    rate_n_s = model.authority_n_mm * model.rate_mm_s
    elapsed = math.cbrt(6.0 * model.mass_kg * max(sunk_m, 0.0) / rate_n_s)
    return force_n / model.authority_n_mm - model.rate_mm_s * elapsed


def _left_surface(model: HeaveModel, depth_m: float, rate_m_s: float, neutral_mm: float
                  ) -> tuple[Reference, ObserverState]:
    """Reference and observer as the vehicle sinks past SURFACED_ABOVE_M from the surface, at
    the measured speed: the column `neutral_mm` (where the sinking showed the strokes passed
    neutral) is taken as neutral, and the observer corrects it within seconds."""
    speed = max(rate_m_s, 0.0)
    return (Reference(depth_m, speed, 0.0),
            ObserverState(depth_m, speed, -model.authority_n_mm * neutral_mm))


def heave_step(model: HeaveModel, settings: HeaveSettings, state: HeaveState, goal: DepthGoal,
               depth_m: float, force_n: float, room_mm: float, limit_mm: float, dt_s: float,
               submerged: bool = True, rate_m_s: float = 0.0) -> tuple[HeaveTerms, HeaveState]:
    """One tick: observe, advance the reference, command the depth column.

    At the surface the model does not hold (the vehicle is partly out of the water): asked to
    go down, the controller gets heavier at full piston speed until the vehicle starts to sink
    (SINKING_BELOW_M below where it floats), puts the strokes back where they passed neutral
    (`_neutral_column_mm`) until it has sunk to SURFACED_ABOVE_M on its momentum, and then
    starts reference and observer there at the measured speed (`_left_surface`); the observer
    corrects the neutral from there. Going back to neutral keeps a goal close under the surface
    from being overshot. A descent that gets no deeper than that within DESCENT_TIMEOUT_S was
    none: the controller gets heavier again. A vehicle that sinks past SURFACED_ABOVE_M before
    it sank SINKING_BELOW_M below where it floated (a depth zero some mm off) starts from
    the neutral its sinking shows all the same.

    Args:
        model: the heave model.
        settings: the HV_* parameters.
        state: the state after the previous tick.
        goal: where to go.
        depth_m: measured depth (m).
        force_n: the model's net downward force at the measured strokes (N).
        room_mm: the smaller stroke room either side of the neutral stroke as observed (mm).
        limit_mm: clamp of the column (mm).
        dt_s: tick (s).
        submerged: False while the vehicle is at the surface (the offset is not learnt there).
        rate_m_s: measured vertical speed (m/s, positive down): the reference's and the
            observer's start as the vehicle leaves the surface.

    Returns:
        The command's terms and the new state.
    """
    observer = observer_step(model, state.observer, depth_m, force_n, settings.observer_rad_s,
                             dt_s, learn=submerged and not state.at_surface)
    goal_m, goal_rate_m_s = goal.depth_m, goal.rate_m_s
    if not submerged and goal_m > depth_m:
        descent, float_m = state.descent, state.float_m
        if float_m is None or not state.at_surface:
            float_m = depth_m
        if descent is not None:
            descent = Descent(descent.column_mm, descent.elapsed_s + dt_s)
            if descent.elapsed_s > DESCENT_TIMEOUT_S:
                descent, float_m = None, depth_m
        elif state.at_surface and depth_m - float_m > SINKING_BELOW_M:
            descent = Descent(_neutral_column_mm(model, depth_m - float_m, force_n), 0.0)
        elif depth_m - float_m < SINKING_BELOW_M / 2.0:  # not yet sinking: follow the float
            float_m += (depth_m - float_m) * min(dt_s / FLOAT_TIME_S, 1.0)
        waiting = HeaveState(Reference(depth_m, 0.0, 0.0),
                             ObserverState(depth_m, 0.0, observer.offset_n), True, descent,
                             float_m)
        heavier = min(force_n / model.authority_n_mm + SURFACE_LEAD_MM, limit_mm)
        column = heavier if descent is None else descent.column_mm
        return HeaveTerms(0.0, 0.0, observer.offset_n, column), waiting
    reference = state.reference
    if state.at_surface and submerged:
        if state.descent is not None:
            neutral_mm = state.descent.column_mm
        else:
            float_m = depth_m if state.float_m is None else state.float_m
            neutral_mm = _neutral_column_mm(model, depth_m - float_m, force_n)
        reference, observer = _left_surface(model, depth_m, rate_m_s, neutral_mm)
    limits = limits_for(model, settings.margin, room_mm, goal.speed_cap_m_s)
    if abs(goal_rate_m_s) > limits.speed:
        limits = Limits(limits.jerk, limits.accel, abs(goal_rate_m_s))
    reference = reference_step(reference, goal_m, goal_rate_m_s, limits, dt_s)
    terms = heave_command(model, reference, observer, settings.feedback_rad_s, limit_mm)
    return terms, HeaveState(reference, observer)
