"""Quiet hold: at a steady hold the pistons stay still, and move only in steps sized from the
estimated buoyancy error, no more often than a minimum interval (as Slocum's hover does: at most
one 35 cc step every 120 s).

The hover latch (`autopilot.core.hover`) decides when a hold is steady; while it is closed this
policy owns the pistons, and the PIDs (or CTRL_TYPE 2) rest. Each tick:

1. An observer (`autopilot.core.heave.observer_step`, driven by the measured strokes) estimates
   depth, vertical speed w and the net buoyancy error F: the net downward force at the present
   strokes, what makes the vehicle drift (M w' = F - D(w)). Under the PIDs it runs on every
   tick of a mode that hovers; under CTRL_TYPE 2, whose own observer estimates the same, it
   takes that estimate over as the hold begins and hands it back as the hold ends
   (`take_over`, `heave.heave_resume`). Its offset is uncertain by 5-20 mN (OBSERVER_SIGMA_N:
   the Bar30's noise through the depth's second derivative and a 32 kg inertia, CTRL_TYPE 2's
   faster estimate taken over), where the smallest step is 10 mN. So while the latch is closed
   a least-squares fit of the heave equation to the depth since the pistons last moved
   (`autopilot.core.buoyancy_fit`, at most the last 30-60 s) estimates the offset too, to 1-3
   mN after 10 s, and F is the two weighed by their variances (`offset_n`), the fit counted
   once it has FIT_MIN_S.
2. Deadband with hysteresis on the depth error e and on where the vehicle will be one interval
   T = HOLD_INTERVAL from now if nothing changes, e + w T + F' T^2 / 2 with F' = (F - D(w)) / M
   (a step now is the last chance before T): a correction starts when either leaves
   +-HOLD_DBAND, and goes on until both are back within HOLD_HYST x HOLD_DBAND.
3. While correcting, at most one step per HOLD_INTERVAL (the first OBSERVER_SETTLE_S after the
   hold began, or at once with an estimate taken over), unless the drift would take the depth
   beyond LIMIT_SHARE of HOVER_BAND before the next step is due. The step gives the constant
   acceleration a that puts the vehicle, T from now, on a slow return to the target (its speed
   then -e_T / R with R = RETURN_INTERVALS T, e_T its error then), and at least the braking
   that stops a drift away from the target before LIMIT_SHARE of HOVER_BAND: the net force
   for it is F* = M a + D(w), and the step is F* - F as mm of the depth column, at most
   HOLD_STEP_MAX.
4. Off the target (beyond HOLD_HYST x HOLD_DBAND) the measured drift, not F, says which way a
   step may go (`directed`): no step away from the target (one braking a return) until the
   vehicle is seen coming back, its error RETURN_SEEN_M smaller than the furthest it went since
   the last step and still shrinking, or moving back faster than RETURN_RATE_M_S; outside the
   deadband a step that does not brake a return goes towards the target by at least the
   smallest step there is. F, within its error, may say "it is about to come back" while it
   is not, and the step it sizes would push the vehicle further out.

The vehicle drifts freely between steps (M = 32 kg against a linear damping of M / 20 s: a
5 mm/s drift coasts 10 cm), so the step brakes the drift as well as cancelling the buoyancy
error. `distribute` turns a step into piston moves: its total stroke (four times the column's
mm) on as few pistons as keep each move at least MIN_STEP_MM (the RC board does not follow a
target change within its 0.3 mm deadband), taking the pistons in turn, so that a step can be as
small as 0.4 mm of one piston (0.01 N) where the four together would make 0.04 N; the moment of
one piston's 0.01 N tilts the vehicle by a few hundredths of a degree.
HOLD_DBAND 0 turns the policy off: the latch then holds the pistons still until the depth
leaves HOVER_BAND, as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.core.buoyancy_fit import RollingBuoyancyFit
from autopilot.core.heave import HeaveModel, ObserverState, observer_step

OBSERVER_RAD_S = 0.4
"""Bandwidth of the hold's observer (rad/s): slow, since the buoyancy error changes only with
the strokes, which it measures, and the Bar30's 2 mm of noise must not become buoyancy steps."""
OBSERVER_SIGMA_N = 0.01
"""The observer's buoyancy offset is taken to be this uncertain (N, one sigma) where it is
weighed against the fit's."""
FIT_MIN_S = 5.0
"""The fit (`RollingBuoyancyFit`) counts once its window is this long (s): over a shorter one
its residuals understate its error (the pistons' last move, the plant's pitch and heave
coupling) and it is tens of mN off where it says a few."""
FIT_SPAN_S = 60.0
"""The fit's window: the last 30 to 60 s (`RollingBuoyancyFit`)."""
RETURN_RATE_M_S = 0.0005
"""Or seen coming back at this speed (m/s; the observer's speed is good to about 0.2 mm/s)."""
OBSERVER_SETTLE_S = 5.0
"""The first step of a hold comes no sooner than this after it began (s), unless early."""
EARLY_AFTER_S = 3.0
"""From this long after the hold began or the last step (s; the pistons have moved and the
observer has seen it), a step comes early when the drift would otherwise take the depth beyond
LIMIT_SHARE of HOVER_BAND before the next step is due."""
RETURN_INTERVALS = 3.0
"""A correction aims to bring the depth back to the target over this many intervals."""
LIMIT_SHARE = 0.5
"""The hold keeps its estimate of the depth within this share of HOVER_BAND: a drift away from
the target is stopped before it, and a step comes early when the drift would pass it before the
next step is due. The other half of the band is for what the estimate does not see: the depth's
zero (fitted over the first half second; as one sample it was 6 mm off at one sigma on the
campaigns' plants), a braking that falls short by the buoyancy estimate's error, the drift
while the pistons move."""
BRAKE_ROOM_SHARE = 0.2
"""A braking is never sized for less room than this share of HOVER_BAND (6 mm of the default
3 cm), even at or past the limit: a harder one would stop the drift in a second or two, faster
than the pistons move and the observer follows, and its error would start a drift the other way
as fast (the vehicle coasts), the next braking harder still."""
RETURN_SEEN_M = 0.002
"""The vehicle is seen coming back once its depth error has shrunk by this much (m, the Bar30
resolves about 2 mm) from the furthest it went since the last step, and it is still moving
back."""
MIN_STEP_MM = 0.4
"""No piston moves by less than this (mm; the RC board's deadband is 0.3 mm)."""


@dataclass(frozen=True, slots=True)
class QuietHoldSettings:
    """The HOLD_* parameters.

    Attributes:
        deadband_m: HOLD_DBAND, depth error (and predicted error) that starts a correction (m);
            0 turns the policy off.
        hysteresis: HOLD_HYST, share of the deadband both must be back within to end it.
        interval_s: HOLD_INTERVAL, the least time between two steps, and the look-ahead (s).
        step_max_mm: HOLD_STEP_MAX, the largest step (mm of the depth column).
    """

    deadband_m: float
    hysteresis: float
    interval_s: float
    step_max_mm: float

    @property
    def enabled(self) -> bool:
        """The policy runs (HOLD_DBAND > 0)."""
        return self.deadband_m > 0.0


@dataclass(frozen=True, slots=True)
class HoldEstimate:
    """What the hold knows this tick.

    Attributes:
        error_m: observed depth minus target (m, positive too deep).
        rate_m_s: observed vertical speed (m/s, positive down).
        buoyancy_error_n: net downward force at the present strokes (N).
        correcting: a correction is under way.
        step_mm: the step made this tick (mm of the depth column; 0 if none).
    """

    error_m: float
    rate_m_s: float
    buoyancy_error_n: float
    correcting: bool
    step_mm: float


def predicted_error_m(model: HeaveModel, error_m: float, rate_m_s: float,
                      buoyancy_error_n: float, horizon_s: float) -> float:
    """Where the depth error will be after horizon_s (s) with the forces of now (m)."""
    accel = (buoyancy_error_n - model.drag_n(rate_m_s)) / model.mass_kg
    return error_m + rate_m_s * horizon_s + 0.5 * accel * horizon_s * horizon_s


def step_for(model: HeaveModel, error_m: float, rate_m_s: float, buoyancy_error_n: float,
             settings: QuietHoldSettings, release_m: float) -> float:
    """The step (mm of the depth column, clamped to HOLD_STEP_MAX) whose net force puts the
    drift, one interval from now, on a slow return to the target, braking a drift away from it
    in time (see the module docstring).

    Args:
        model: the heave model.
        error_m: depth error (m, positive too deep).
        rate_m_s: vertical speed (m/s, positive down).
        buoyancy_error_n: net downward force at the present strokes (N).
        settings: the HOLD_* parameters.
        release_m: HOVER_BAND, where the hold ends (m).
    """
    t = settings.interval_s
    r = RETURN_INTERVALS * t
    accel = -(rate_m_s + (error_m + rate_m_s * t) / r) / (t + t * t / (2.0 * r))
    if error_m * rate_m_s > 0.0:  # drifting away: stop before LIMIT_SHARE of the band
        room = max(LIMIT_SHARE * release_m - abs(error_m), BRAKE_ROOM_SHARE * release_m)
        brake = rate_m_s * rate_m_s / (2.0 * room)
        accel = math.copysign(max(abs(accel), brake), -rate_m_s)
    force_n = model.mass_kg * accel + model.drag_n(rate_m_s)
    step = (force_n - buoyancy_error_n) / model.authority_n_mm
    return max(-settings.step_max_mm, min(settings.step_max_mm, step))


def directed(step_mm: float, error_m: float, returning: bool, inner_m: float, outer_m: float,
             least_mm: float) -> float:
    """A step (mm of the depth column, positive down) with the direction the measured drift
    gives it (the module docstring, 4): off the target (beyond `inner_m`) no step away from it
    unless the vehicle is seen `returning`; outside the deadband (`outer_m`) a step that is not
    one braking a return goes towards the target by at least `least_mm`."""
    sense = math.copysign(1.0, error_m)  # a step of -sense goes towards the target
    towards = -step_mm * sense
    if abs(error_m) > inner_m and not returning:
        towards = max(towards, 0.0)
    if abs(error_m) > outer_m and towards >= 0.0:
        towards = max(towards, least_mm)
    return -sense * towards


def distribute(step_mm: float, column: NDArray[np.float64], first: int) -> NDArray[np.float64]:
    """A step of the depth column (mm) as piston moves: the column's total stroke on as few
    pistons (at least one, at most all) as keep each move at least MIN_STEP_MM, from piston
    `first` on in turn. A total under MIN_STEP_MM is rounded to the nearest of 0 and one
    piston's MIN_STEP_MM (the smallest step there is).

    Args:
        step_mm: the step, mm of the depth column (each piston's share of it).
        column: the mixer's depth column, the sign of each piston's move (4,).
        first: the piston to start with.
    """
    moves = np.zeros(len(column))
    total_mm = abs(step_mm) * len(column)
    if total_mm < MIN_STEP_MM / 2.0:
        return moves
    total_mm = max(total_mm, MIN_STEP_MM)
    count = max(1, min(len(column), int(total_mm / MIN_STEP_MM)))
    for k in range(count):
        index = (first + k) % len(column)
        moves[index] = float(column[index]) * math.copysign(total_mm / count, step_mm)
    return moves


class QuietHold:
    """The policy's state: its observer, run on every closed-loop tick of a mode that hovers (so
    that it has converged when the latch closes), and the steps of the present hold."""

    def __init__(self) -> None:
        self._observer: ObserverState | None = None
        self._model: HeaveModel | None = None
        self._force_n = 0.0
        self._since_s: float | None = None
        self._settle_s = OBSERVER_SETTLE_S
        self._last_step_s: float | None = None
        self._furthest_m = 0.0
        self._fit = RollingBuoyancyFit(FIT_SPAN_S)
        self._correcting = False
        self._next_piston = 0
        self.stepped = False
        """A step has been made since the hold began (the controller must restart after it)."""
        self.last: HoldEstimate | None = None
        """The last held tick's estimate (None outside a hold)."""

    @property
    def observer(self) -> ObserverState | None:
        """The observer's estimate (None before the first `observe` or `take_over`)."""
        return self._observer

    def take_over(self, observer: ObserverState) -> None:
        """Go on from another observer of the same depth, speed and buoyancy offset (CTRL_TYPE
        2's, as a hold begins): one estimate handed over, not two running side by side. It
        has converged, so the hold's first step may come at once: CTRL_TYPE 2's strokes, held
        where its last tick left them, are off its estimated neutral by up to a millimetre
        (0.05 N, a terminal drift of 3 cm/s), which waiting OBSERVER_SETTLE_S would let grow."""
        self._observer = observer
        self._settle_s = 0.0

    @property
    def begun(self) -> bool:
        """The present hold has had its first `step`."""
        return self._since_s is not None

    def forget(self) -> None:
        """Forget everything, the observer too (a mode change, a restart)."""
        self._observer = None
        self.end()

    def end(self) -> None:
        """The hold ended (the latch opened): its steps are forgotten, not the observer."""
        self._since_s = None
        self._settle_s = OBSERVER_SETTLE_S
        self._last_step_s = None
        self._furthest_m = 0.0
        self._correcting = False
        self.stepped = False
        self.last = None

    def observe(self, model: HeaveModel, depth_m: float, rate_m_s: float, force_n: float,
                dt_s: float) -> None:
        """One tick of the observer.

        Args:
            model: the heave model.
            depth_m: measured depth (m).
            rate_m_s: estimated vertical speed (m/s), to start the observer.
            force_n: the model's net downward force at the measured strokes (N).
            dt_s: time since the last tick (s).
        """
        self._model, self._force_n = model, force_n
        if self._observer is None:
            self._observer = ObserverState(depth_m, rate_m_s, model.drag_n(rate_m_s) - force_n)
        else:
            self._observer = observer_step(model, self._observer, depth_m, force_n,
                                           OBSERVER_RAD_S, dt_s)
        if self._since_s is not None:
            self._fit.add(model, depth_m, self._observer.rate_m_s, force_n, dt_s)

    def offset_n(self) -> float:
        """The buoyancy offset the hold steps from (N, down): the observer's and the fit's,
        weighed by their variances (the fit counted once its window has FIT_MIN_S)."""
        assert self._observer is not None
        observed = self._observer.offset_n
        fitted = self._fit.offset()
        if fitted is None or self._fit.window_s < FIT_MIN_S:
            return observed
        offset, sigma = fitted
        weight = OBSERVER_SIGMA_N ** 2 / (OBSERVER_SIGMA_N ** 2 + sigma ** 2)
        return weight * offset + (1.0 - weight) * observed

    def step(self, settings: QuietHoldSettings, column: NDArray[np.float64], target_m: float,
             release_m: float, now_s: float) -> NDArray[np.float64]:
        """One tick of a closed latch, after `observe`: the piston moves to make now (mm,
        zeros for none).

        Args:
            settings: the HOLD_* parameters.
            column: the mixer's depth column (4,), the sign of each piston's move.
            target_m: the depth target (m).
            release_m: HOVER_BAND, the depth error where the hold ends (m).
            now_s: time of this tick (s).
        """
        observed, model = self._observer, self._model
        assert observed is not None and model is not None, "observe() comes first"
        if self._since_s is None:
            self._since_s = now_s
            self._fit.restart()
        error = observed.depth_m - target_m
        self._furthest_m = max(self._furthest_m, abs(error))
        buoyancy = self._force_n + self.offset_n()
        returning = (error * observed.rate_m_s < 0.0
                     and (abs(error) < self._furthest_m - RETURN_SEEN_M
                          or abs(observed.rate_m_s) > RETURN_RATE_M_S))
        predicted = predicted_error_m(model, error, observed.rate_m_s, buoyancy,
                                      settings.interval_s)
        outer = settings.deadband_m
        inner = settings.hysteresis * outer
        if abs(error) > outer or abs(predicted) > outer:
            self._correcting = True
        elif abs(error) < inner and abs(predicted) < inner:
            self._correcting = False
        if self._last_step_s is None:
            next_s = self._since_s + self._settle_s
        else:
            next_s = self._last_step_s + settings.interval_s
        due = now_s >= next_s - 1e-9
        settled_s = self._since_s if self._last_step_s is None else self._last_step_s
        if not due and now_s - settled_s >= EARLY_AFTER_S:
            ahead = predicted_error_m(model, error, observed.rate_m_s, buoyancy, next_s - now_s)
            due = abs(ahead) > LIMIT_SHARE * release_m  # past the limit before then
        step = 0.0
        moves = np.zeros(len(column))
        if self._correcting and due:
            wanted = step_for(model, error, observed.rate_m_s, buoyancy, settings, release_m)
            wanted = directed(wanted, error, returning, inner, outer, MIN_STEP_MM / len(column))
            moves = distribute(wanted, column, self._next_piston)
            moved = int(np.count_nonzero(moves))
            if moved:
                step = wanted
                self._next_piston = (self._next_piston + moved) % len(column)
                self._last_step_s = now_s
                self._furthest_m = abs(error)
                self._fit.restart()
                self.stepped = True
        self.last = HoldEstimate(error, observed.rate_m_s, buoyancy, self._correcting, step)
        return moves
