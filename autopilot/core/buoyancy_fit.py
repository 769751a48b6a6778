"""The quiet hold's buoyancy estimate: the heave equation fitted by least squares to the depth
since the pistons last moved.

While the pistons are still the net buoyancy error is a constant, and the depth samples of a
few seconds say more about it than any observer's gain: the heave equation
M z'' + D(z') = F(t) + b (F the model's net downward force at the measured strokes, b the
constant offset), integrated twice from the window's start (s = t - t0), is

    M (z - z0) + c I(z - z0) + Q - FF = M w0 s + b s^2 / 2

where I is the integral of the depth over the window, FF the double integral of F, Q the double
integral of the quadratic drag at the observer's speed and c the linear damping: the left side
is known each tick, the right side a polynomial in s, linear in (w0, b) with no derivative of a
noisy depth. `BuoyancyFit` keeps the running sums of that least-squares fit (O(1) a tick) and
gives b with its standard error, from the residuals. Over a window of T seconds of 50 Hz samples
with sigma_z of depth noise the error of b is about 2 sqrt(180 / (50 T)) M sigma_z / T^2 (with
an intercept): 1 mN over 10 s at the Bar30's 3 mm, against 5-20 mN for the 0.4 rad/s observer
(autopilot/core/quiet_hold.py).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.core.heave import HeaveModel


class BuoyancyFit:
    """A least-squares fit of the buoyancy offset b (N, down) over a window that `restart`
    begins; `add` one tick at a time."""

    def __init__(self) -> None:
        self.restart()

    def restart(self) -> None:
        """A new window from the next sample (a hold begins, or its pistons have just moved)."""
        self._n = 0
        self._s = 0.0
        self._z0 = 0.0
        self._z_integral = 0.0
        self._force_integral = 0.0
        self._force_double = 0.0
        self._quad_integral = 0.0
        self._quad_double = 0.0
        self._normal = np.zeros((3, 3))
        self._rhs = np.zeros(3)
        self._yy = 0.0

    @property
    def window_s(self) -> float:
        """The window's length so far (s)."""
        return self._s

    def add(self, model: HeaveModel, depth_m: float, rate_m_s: float, force_n: float,
            dt_s: float) -> None:
        """One tick's sample.

        Args:
            model: the heave model.
            depth_m: measured depth (m).
            rate_m_s: the observer's vertical speed (m/s), for the small quadratic drag only.
            force_n: the model's net downward force at the measured strokes (N).
            dt_s: time since the last sample (s).
        """
        if self._n == 0:
            self._z0 = depth_m
        else:
            self._s += dt_s
            self._z_integral += (depth_m - self._z0) * dt_s
            self._force_integral += force_n * dt_s
            self._force_double += self._force_integral * dt_s
            self._quad_integral += model.quadratic_kg_m * rate_m_s * abs(rate_m_s) * dt_s
            self._quad_double += self._quad_integral * dt_s
        s = self._s
        y = (model.mass_kg * (depth_m - self._z0) + model.linear_n_s_m * self._z_integral
             + self._quad_double - self._force_double)
        basis = np.array([1.0, s, 0.5 * s * s])
        self._normal += np.outer(basis, basis)
        self._rhs += basis * y
        self._yy += y * y
        self._n += 1

    def offset(self) -> tuple[float, float] | None:
        """b (N, down) and its standard error (N), or None before the window holds enough."""
        if self._n < 10 or self._s <= 0.0:
            return None
        try:
            inverse = np.linalg.inv(self._normal)
        except np.linalg.LinAlgError:
            return None
        theta = inverse @ self._rhs
        residual = max(self._yy - float(theta @ self._rhs), 0.0)
        variance = residual / (self._n - 3)
        return float(theta[2]), math.sqrt(variance * float(inverse[2, 2]))


class RollingBuoyancyFit:
    """A `BuoyancyFit` over the last span_s / 2 to span_s (s): a second fit starts half way
    through the first's span and replaces it at the span's end, so that a long hold's estimate
    rests on at least half a span of samples and on none older than a span (what the fit does
    not model, a slow change of the buoyancy, does not build up)."""

    def __init__(self, span_s: float) -> None:
        self._span_s = span_s
        self._current = BuoyancyFit()
        self._next: BuoyancyFit | None = None

    def restart(self) -> None:
        """Forget every sample."""
        self._current.restart()
        self._next = None

    @property
    def window_s(self) -> float:
        """The window of the estimate given (s)."""
        return self._current.window_s

    def add(self, model: HeaveModel, depth_m: float, rate_m_s: float, force_n: float,
            dt_s: float) -> None:
        """One tick's sample (`BuoyancyFit.add`)."""
        if self._next is None and self._current.window_s >= self._span_s / 2.0:
            self._next = BuoyancyFit()
        self._current.add(model, depth_m, rate_m_s, force_n, dt_s)
        if self._next is not None:
            self._next.add(model, depth_m, rate_m_s, force_n, dt_s)
            if self._current.window_s >= self._span_s:
                self._current, self._next = self._next, None

    def offset(self) -> tuple[float, float] | None:
        """b (N, down) and its standard error (N) (`BuoyancyFit.offset`)."""
        return self._current.offset()
