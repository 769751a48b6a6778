"""The depth, roll and pitch controllers: PID terms, the paper's mixer and the wrench allocation.

`pid_step` is a pure PID on one axis: derivative on the measurement (no kick on set-point
changes) through a first-order filter, the integrator stored as its contribution to the output
(so changing I does not bump the output) and clamped to IMAX, the output clamped to a range, and
conditional integration as anti-windup: while the allocation reports that an axis could not be
met in one direction, the integrator does not grow further in that direction.

`controller_step` runs the three PIDs and turns their outputs into piston strokes in one of two
ways (`ControllerType`, parameter CTRL_TYPE):

- PAPER_MIXER (section IV of the paper): u_total = u_OL + M v with u_OL = pinv(B)(0 - g0) and M the
  paper's mixer. u_total is not sent as is: the bounded allocation is asked for the feasible
  stroke whose wrench is closest to the wrench of u_total, so the command never leaves the stroke.
- WRENCH: each PID output v_j (mm of its mixer column) is scaled to the wrench that column makes
  per mm, a_j, and the hydrostatic restoring force and moments at the target attitude are fed
  forward, so the allocation is asked for tau = g_ff(target attitude) + a * v. Holding 15 degrees
  of pitch then needs no integrator.

Gains are in mm of the mixer column per unit of error for both, so the choice needs no retuning.
The allocation's one free direction (FL + BR against BL + FR moves none of Z, K, M) is always
resolved towards the trim (`Allocation.towards`), so that the pistons never wander along it.

The pistons move at about 4.8 mm/s, so set points are shaped before the PIDs see them
(`autopilot.core.setpoints`), and the planned rates feed the derivative terms.
The mixer's columns carry the paper's pattern (all four for depth, left against right for roll,
front against back for pitch); their signs come from B so that a positive PID output makes the
vehicle deeper, rolled right-down and pitched nose-up (FRD, DESIGN.md section 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from autopilot.core.heave import HeaveTerms
from autopilot.core.params import ControllerType
from autopilot.core.setpoints import AxisRates, Measurement, Targets
from autopilot.model.allocation import AllocationWeights, BoundedAllocator

FloatArray = NDArray[np.float64]

AXES: tuple[str, str, str] = ("DEPTH", "ROLL", "PITCH")
WRENCH_ROWS: tuple[int, int, int] = (2, 3, 4)  # Z, K, M of [X, Y, Z, K, M, N]


@dataclass(frozen=True, slots=True)
class PidGains:
    """Gains of one PID; output in mm of the axis' mixer column.

    Attributes:
        kp: proportional gain, mm per unit of error.
        ki: integral gain, mm per (unit of error * s).
        kd: derivative gain, mm per (unit / s).
        imax_mm: limit of the integrator's contribution, mm.
        d_filter_hz: cut-off of the first-order filter on the measured derivative, Hz.
        deadband: errors within +-this count as none for P and I (unit of the error); 0: none.
    """

    kp: float
    ki: float
    kd: float
    imax_mm: float
    d_filter_hz: float
    deadband: float = 0.0


@dataclass(frozen=True, slots=True)
class PidState:
    """What a PID remembers between steps.

    Attributes:
        integrator_mm: the integral term's contribution to the output, mm.
        last_measurement: the previous measurement, None before the first step.
        rate: filtered derivative of the measurement, units per s.
    """

    integrator_mm: float = 0.0
    last_measurement: float | None = None
    rate: float = 0.0


@dataclass(frozen=True, slots=True)
class PidTerms:
    """One step's terms, mm: output = clamp(p + i + d)."""

    p_mm: float
    i_mm: float
    d_mm: float
    output_mm: float


def pid_step(
    gains: PidGains,
    state: PidState,
    target: float,
    measurement: float,
    dt_s: float,
    output_limit_mm: float,
    blocked: int = 0,
    measured_rate: float | None = None,
    target_rate: float = 0.0,
) -> tuple[PidTerms, PidState]:
    """One PID step.

    Args:
        gains: the gains.
        state: state after the previous step.
        target: set point (m or rad).
        measurement: measured value, same unit.
        dt_s: time since the previous step, s; 0 repeats the terms without integrating.
        output_limit_mm: the output is clamped to +-this, mm (the stroke).
        blocked: anti-windup from the allocation: +1 when more output could not be delivered,
            -1 when less could not, 0 when the axis was met.
        measured_rate: the measurement's rate from a sensor or an estimator (gyro, depth
            tracker), units/s; None: the finite difference of the measurements. Filtered
            either way.
        target_rate: the set point's planned rate (a profiled depth), units/s; the derivative
            term acts on the filtered measured rate against it, so a jump of the requested
            target never kicks.

    Returns:
        The terms of this step and the new state.
    """
    error = _outside(target - measurement, gains.deadband)
    rate = state.rate
    if dt_s > 0.0 and (measured_rate is not None or state.last_measurement is not None):
        if measured_rate is not None:
            raw_rate = measured_rate
        else:
            assert state.last_measurement is not None
            raw_rate = (measurement - state.last_measurement) / dt_s
        alpha = dt_s / (dt_s + 1.0 / (2.0 * math.pi * gains.d_filter_hz))
        rate += alpha * (raw_rate - rate)
    p_mm = gains.kp * error
    d_mm = gains.kd * (target_rate - rate)
    integrator = state.integrator_mm
    increment = gains.ki * error * dt_s
    unclamped = p_mm + integrator + d_mm
    pushes_up = increment > 0.0 and (blocked > 0 or unclamped >= output_limit_mm)
    pushes_down = increment < 0.0 and (blocked < 0 or unclamped <= -output_limit_mm)
    if not (pushes_up or pushes_down):
        integrator = _clamp(integrator + increment, gains.imax_mm)
    output = _clamp(p_mm + integrator + d_mm, output_limit_mm)
    terms = PidTerms(p_mm, integrator, d_mm, output)
    return terms, PidState(integrator, measurement, rate)


def pid_bumpless(
    gains: PidGains,
    target: float,
    measurement: float,
    output_mm: float,
    rate: float = 0.0,
    target_rate: float = 0.0,
) -> PidState:
    """The state from which the next step outputs `output_mm` (bumpless transfer).

    The derivative filter starts at the measured `rate`, and the integrator takes what the
    proportional and derivative terms do not give, within IMAX.

    Args:
        gains: the gains.
        target: the new set point.
        measurement: the current measurement.
        output_mm: the output the PID should continue from, mm.
        rate: the measurement's current rate, units/s.
        target_rate: the set point's planned rate, units/s.

    Returns:
        The initial state.
    """
    error = _outside(target - measurement, gains.deadband)
    derivative = gains.kd * (target_rate - rate)
    integrator = _clamp(output_mm - gains.kp * error - derivative, gains.imax_mm)
    return PidState(integrator, measurement, rate)


def _outside(error: float, deadband: float) -> float:
    """The part of `error` beyond +-deadband (continuous, zero inside)."""
    return error - max(-deadband, min(deadband, error))


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


@dataclass(frozen=True, slots=True)
class Allocation:
    """The model's linearisation the controllers allocate with.

    Attributes:
        b: allocation matrix B (6, 4), wrench per mm of stroke, linearised at level.
        g0: wrench with every stroke at 0 (6,), so that wrench ~= g0 + B @ stroke_mm.
        trim_mm: the paper's u_OL = pinv(B)(0 - g0), mm (4,).
        mixer: the paper's mixer (4, 3), entries +-1, columns DEPTH, ROLL, PITCH.
        authority: wrench per mm of each mixer column on its own row (3,), N/mm and N m/mm.
        null: unit stroke direction (4,) that changes none of Z, K, M (FL + BR against BL + FR).
        lower_mm: stroke lower bounds (4,).
        upper_mm: stroke upper bounds (4,).
    """

    b: FloatArray
    g0: FloatArray
    trim_mm: FloatArray
    mixer: FloatArray
    authority: FloatArray
    null: FloatArray
    lower_mm: FloatArray
    upper_mm: FloatArray
    _floats: _AllocationFloats = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_floats", _AllocationFloats(self))

    @classmethod
    def build(
        cls, b: FloatArray, g0: FloatArray, trim_mm: FloatArray,
        lower_mm: FloatArray, upper_mm: FloatArray,
    ) -> Allocation:
        """Derive the mixer and the authorities from B.

        Args:
            b: allocation matrix (6, 4) per mm.
            g0: wrench at zero stroke (6,).
            trim_mm: u_OL (4,), mm.
            lower_mm: stroke lower bounds (4,), mm.
            upper_mm: stroke upper bounds (4,), mm.

        Returns:
            The allocation with the mixer whose columns follow the signs of B's Z, K, M rows.
        """
        mixer = np.sign(b[list(WRENCH_ROWS), :]).T
        authority = np.array([b[row] @ mixer[:, j] for j, row in enumerate(WRENCH_ROWS)])
        null = np.linalg.svd(b[list(WRENCH_ROWS), :])[2][-1]
        arrays = [np.array(a, dtype=np.float64) for a in (b, g0, trim_mm, lower_mm, upper_mm)]
        for array in (*arrays, mixer, authority, null):
            array.setflags(write=False)
        return cls(arrays[0], arrays[1], arrays[2], mixer, authority, null, arrays[3], arrays[4])

    def towards(self, stroke_mm: FloatArray, reference_mm: FloatArray) -> FloatArray:
        """`stroke_mm` moved along the null direction as close to `reference_mm` as the stroke
        limits allow: the same Z, K, M with no piston travel the wrench does not need."""
        return np.array(self._towards(stroke_mm.tolist(), reference_mm.tolist()))

    def _towards(self, stroke_mm: list[float], reference_mm: list[float]) -> list[float]:
        """`towards` in plain floats (the controller's hot path)."""
        null = self._floats.null
        wanted = 0.0
        for n, r, s in zip(null, reference_mm, stroke_mm, strict=True):
            wanted += n * (r - s)
        low, high = -math.inf, math.inf
        for n, s, lo, hi in zip(null, stroke_mm, self._floats.lower, self._floats.upper,
                                strict=True):
            if abs(n) > 1e-12:
                a, b = (lo - s) / n, (hi - s) / n
                low, high = max(low, min(a, b)), min(high, max(a, b))
        step = min(max(wanted, low), high) if low <= high else 0.0
        return [min(max(s + step * n, lo), hi) for s, n, lo, hi in
                zip(stroke_mm, null, self._floats.lower, self._floats.upper, strict=True)]

    def wrench(self, stroke_mm: FloatArray) -> FloatArray:
        """Linearised wrench rows Z, K, M of a stroke, N and N m (3,)."""
        result: FloatArray = self._floats.g0_array + self._floats.b_array @ stroke_mm
        return result

    def allocate(self, wanted: list[float], weights: AllocationWeights) -> list[float]:
        """The strokes within limits whose linearised wrench rows Z, K, M best meet `wanted`
        (`allocate_bounded`), moved along the null direction towards the trim (mm)."""
        kept = self._floats.allocator
        if kept is None or kept[0] != weights:
            kept = (weights, BoundedAllocator(self.b, weights, self.lower_mm, self.upper_mm))
            self._floats.allocator = kept
        tau = [w - g for w, g in zip(wanted, self._floats.g0, strict=True)]
        return self._towards(kept[1].solve(tau), self._floats.trim)

    @property
    def span_mm(self) -> float:
        """The longest stroke (mm): the PIDs' output limit."""
        return self._floats.span_mm

    @property
    def authority_list(self) -> list[float]:
        """`authority` as floats."""
        return self._floats.authority


class _AllocationFloats:
    """An `Allocation`'s arrays as plain floats (the controller's per-tick arithmetic is on
    vectors of three and four, where numpy's per-call cost is most of the work), and the
    allocator for the weights last used (a cache: it changes no result)."""

    def __init__(self, allocation: Allocation) -> None:
        rows = list(WRENCH_ROWS)
        self.b_array: FloatArray = allocation.b[rows]
        self.g0_array: FloatArray = allocation.g0[rows]
        self.g0: list[float] = self.g0_array.tolist()
        self.null: list[float] = allocation.null.tolist()
        self.trim: list[float] = allocation.trim_mm.tolist()
        self.lower: list[float] = allocation.lower_mm.tolist()
        self.upper: list[float] = allocation.upper_mm.tolist()
        self.authority: list[float] = allocation.authority.tolist()
        self.span_mm: float = max(hi - lo for lo, hi in zip(self.lower, self.upper, strict=True))
        self.allocator: tuple[AllocationWeights, BoundedAllocator] | None = None


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One controller step.

    Attributes:
        stroke_mm: the piston targets, within the stroke (4,).
        terms: PID terms of DEPTH, ROLL, PITCH.
        wrench_wanted: wrench rows Z, K, M asked of the allocation (3,).
        wrench_achieved: linearised wrench of `stroke_mm` (3,).
        blocked: per axis +1/-1 when the allocation could not meet it upwards/downwards.
        heave: CTRL_TYPE 2's depth command and its parts when it gave the depth column.
    """

    stroke_mm: FloatArray
    terms: tuple[PidTerms, PidTerms, PidTerms]
    wrench_wanted: FloatArray
    wrench_achieved: FloatArray
    blocked: tuple[int, int, int]
    heave: HeaveTerms | None = None


@dataclass(frozen=True, slots=True)
class ControllerState:
    """The three PID states and last step's anti-windup flags."""

    pids: tuple[PidState, PidState, PidState] = field(
        default_factory=lambda: (PidState(), PidState(), PidState())
    )
    blocked: tuple[int, int, int] = (0, 0, 0)


def controller_step(
    kind: ControllerType,
    allocation: Allocation,
    *,
    gains: tuple[PidGains, PidGains, PidGains],
    weights: AllocationWeights,
    state: ControllerState,
    targets: Targets,
    measured: Measurement,
    feed_forward: FloatArray,
    dt_s: float,
    depth_override_mm: float | None = None,
    measured_rates: AxisRates | None = None,
    target_rates: AxisRates | None = None,
) -> tuple[ControlOutput, ControllerState]:
    """Three PIDs and the allocation for one tick.

    The allocation leaves one direction free (FL + BR against BL + FR changes none of Z, K, M);
    it is always resolved towards the trim, so that the pistons never wander along it.

    Args:
        kind: the mixer or the wrench allocation.
        allocation: the model's linearisation.
        gains: DEPTH, ROLL, PITCH gains.
        weights: allocation weights on heave, roll and pitch.
        state: the controller's state.
        targets: set points.
        measured: depth, roll and pitch estimates.
        feed_forward: WRENCH only: wrench rows Z, K, M the allocation must add to the PID
            demand so that the vehicle is in equilibrium at the target attitude (3,).
        dt_s: time step, s.
        depth_override_mm: when given (STABILIZE), the DEPTH column takes this output from the
            pilot and the depth PID is left as it was.
        measured_rates: depth rate (m/s), roll and pitch rates (rad/s) for the derivative
            terms; None: finite differences of `measured`.
        target_rates: planned rates of the set points (the depth profile's), same units.

    Returns:
        The output and the new state.
    """
    limit_mm = allocation.span_mm
    rates: tuple[float | None, ...] = (
        (None, None, None) if measured_rates is None else measured_rates.as_tuple()
    )
    planned = (0.0, 0.0, 0.0) if target_rates is None else target_rates.as_tuple()
    steps = [
        pid_step(g, s, t, m, dt_s, limit_mm, blocked, rate, plan)
        for g, s, t, m, blocked, rate, plan in zip(
            gains, state.pids, targets.as_tuple(), measured.as_tuple(), state.blocked, rates,
            planned, strict=True,
        )
    ]
    if depth_override_mm is not None:
        steps[0] = (PidTerms(0.0, 0.0, 0.0, depth_override_mm), state.pids[0])
    v = [terms.output_mm for terms, _ in steps]
    if kind is ControllerType.PAPER_MIXER:
        wanted = allocation.wrench(allocation.trim_mm + allocation.mixer @ v).tolist()
    else:
        wanted = [f + a * out for f, a, out in zip(feed_forward.tolist(), allocation.authority_list,
                                                   v, strict=True)]
    stroke = np.array(allocation.allocate(wanted, weights))
    achieved = allocation.wrench(stroke)
    blocked = blocked_axes(wanted, achieved.tolist(), allocation.authority_list)
    output = ControlOutput(
        stroke, (steps[0][0], steps[1][0], steps[2][0]), np.array(wanted), achieved, blocked
    )
    return output, ControllerState((steps[0][1], steps[1][1], steps[2][1]), blocked)


def controller_bumpless(
    kind: ControllerType,
    allocation: Allocation,
    *,
    gains: tuple[PidGains, PidGains, PidGains],
    targets: Targets,
    measured: Measurement,
    feed_forward: FloatArray,
    stroke_mm: FloatArray,
    measured_rates: AxisRates | None = None,
    target_rates: AxisRates | None = None,
) -> ControllerState:
    """The state from which the controller continues from `stroke_mm` without a jump.

    Args:
        kind: the mixer or the wrench allocation.
        allocation: the model's linearisation.
        gains: DEPTH, ROLL, PITCH gains.
        targets: the new set points.
        measured: the current estimates.
        feed_forward: as for `controller_step`.
        stroke_mm: the piston command in force now (4,).
        measured_rates: as for `controller_step`.
        target_rates: as for `controller_step`.

    Returns:
        The initial controller state.
    """
    if kind is ControllerType.PAPER_MIXER:
        v = allocation.mixer.T @ (stroke_mm - allocation.trim_mm) / allocation.mixer.shape[0]
    else:
        v = (allocation.wrench(stroke_mm) - feed_forward) / allocation.authority
    rates = (0.0, 0.0, 0.0) if measured_rates is None else measured_rates.as_tuple()
    planned = (0.0, 0.0, 0.0) if target_rates is None else target_rates.as_tuple()
    pids = tuple(
        pid_bumpless(g, t, m, float(out), rate, plan)
        for g, t, m, out, rate, plan in zip(
            gains, targets.as_tuple(), measured.as_tuple(), v, rates, planned, strict=True
        )
    )
    return ControllerState((pids[0], pids[1], pids[2]))


def blocked_axes(
    wanted: list[float], achieved: list[float], authority: list[float], margin_mm: float = 0.1
) -> tuple[int, int, int]:
    """+1/-1 per axis where the achieved wrench falls short of the wanted one by more than
    the wrench of `margin_mm` of that axis' mixer column."""
    flags = [0, 0, 0]
    for axis, (w, a, auth) in enumerate(zip(wanted, achieved, authority, strict=True)):
        shortfall = w - a
        if abs(shortfall) > margin_mm * auth:
            flags[axis] = 1 if shortfall > 0.0 else -1 if shortfall < 0.0 else 0
    return (flags[0], flags[1], flags[2])
