"""The restoring wrench the plant integrates, taken from the vehicle model's hydrostatics.

`autopilot.model.hydrostatics.restoring_wrench` is the one hydrostatics of the project. The
plant calls it directly whenever any part of the vehicle may be out of the water. Fully
submerged, the model's wrench has Fossen's form (2011, section 4.1, and the `gvect`
vector): with d the world's down direction in body axes,

    F = F_z d,    M = m x d,    F_z = (m - rho V) g,    m = g (sum m_j r_j - rho sum V_i r_i),

where V and sum V_i r_i are the fixed parts' plus each piston's A s and A s (root + dir s / 2).
So F_z is affine and each component of m quadratic in every piston's stroke, one piston at a
time. `Restoring` reads F_z and m off the model (two calls give all four numbers: at level
and at 90 degrees of roll) at strokes 0, 50 and 100 mm of each piston and keeps the quadratic
coefficients; the plant then evaluates the submerged wrench with a dozen multiplications per
call instead of a numpy call. tests/sim/test_restoring.py checks the two against each other at
random strokes and attitudes.

A plant perturbation may move the centre of mass by c and the centre of buoyancy by b (body
axes, m) from where the parts put them: gravity W = M g then acts at CoM + c and the buoyant
force B (the submerged part's) at CoB + b, which adds (W c - B b) x d to the moment about the
origin. Submerged, B = W - F_z, so m gains g M c - (M g - F_z) b.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autopilot.model.hydrostatics import GRAVITY_M_S2, restoring_wrench
from autopilot.model.mass import total_mass_kg
from autopilot.model.vehicle import VehicleModel

Wrench = tuple[float, float, float, float, float, float]
Submerged = tuple[float, float, float, float]
"""F_z (N, positive down) and the moment vector m = (m_x, m_y, m_z) (N m), body frame."""

_SAMPLE_MM = 50.0


class Restoring:
    """The model's restoring wrench for one vehicle in water of one density."""

    def __init__(self, model: VehicleModel, rho_kg_m3: float, *,
                 com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 cob_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Sample the model's submerged wrench to get its stroke polynomials.

        Args:
            model: the vehicle (the plant's, perturbed or not).
            rho_kg_m3: water density (kg/m^3).
            com_offset_m: the centre of mass moved by this (body FRD, m).
            cob_offset_m: the centre of buoyancy moved by this (body FRD, m).
        """
        self._model = model
        self._rho = rho_kg_m3
        self._weight_n = total_mass_kg(model) * GRAVITY_M_S2
        self._com = com_offset_m
        self._cob = cob_offset_m
        self._moved = any(v != 0.0 for v in (*com_offset_m, *cob_offset_m))
        base = np.array(self._read([0.0, 0.0, 0.0, 0.0]))
        linear = []
        quadratic = []
        for piston in range(4):
            strokes = [0.0, 0.0, 0.0, 0.0]
            strokes[piston] = _SAMPLE_MM
            mid = np.array(self._read(strokes))
            strokes[piston] = 2.0 * _SAMPLE_MM
            far = np.array(self._read(strokes))
            c = (far - 2.0 * mid + base) / (2.0 * _SAMPLE_MM**2)
            b = (mid - base) / _SAMPLE_MM - c * _SAMPLE_MM
            linear.append(tuple(float(v) for v in b))
            quadratic.append(tuple(float(v) for v in c))
        self._base: Submerged = (float(base[0]), float(base[1]), float(base[2]), float(base[3]))
        self._linear = tuple(linear)
        self._quadratic = tuple(quadratic)
        self._last_strokes: tuple[float, ...] = ()
        self._last: Submerged = self._base

    def submerged(self, stroke_mm: Sequence[float]) -> Submerged:
        """F_z (N) and m (N m) of the fully submerged vehicle at these strokes.

        Args:
            stroke_mm: the four piston extensions (mm), FL BL BR FR.

        Returns:
            (F_z, m_x, m_y, m_z): the wrench is (F_z d, m x d) for the down direction d.
        """
        key = tuple(stroke_mm)
        if key == self._last_strokes:
            return self._last
        fz, mx, my, mz = self._base
        for s, b, c in zip(stroke_mm, self._linear, self._quadratic, strict=True):
            fz += (b[0] + c[0] * s) * s
            mx += (b[1] + c[1] * s) * s
            my += (b[2] + c[2] * s) * s
            mz += (b[3] + c[3] * s) * s
        if self._moved:
            weight, buoyancy = self._weight_n, self._weight_n - fz
            mx += weight * self._com[0] - buoyancy * self._cob[0]
            my += weight * self._com[1] - buoyancy * self._cob[1]
            mz += weight * self._com[2] - buoyancy * self._cob[2]
        self._last_strokes = key
        self._last = (fz, mx, my, mz)
        return self._last

    def near_surface(
        self, stroke_mm: Sequence[float], roll_rad: float, pitch_rad: float, depth_m: float
    ) -> Wrench:
        """The model's wrench with partial submergence (N, N m), body frame, about the origin.

        Args:
            stroke_mm: the four piston extensions (mm).
            roll_rad: roll (rad).
            pitch_rad: pitch (rad).
            depth_m: depth of the body origin (m).
        """
        w = restoring_wrench(self._model, stroke_mm, self._rho, roll_rad, pitch_rad, depth_m)
        wrench = (float(w[0]), float(w[1]), float(w[2]), float(w[3]), float(w[4]), float(w[5]))
        if not self._moved:
            return wrench
        cp = math.cos(pitch_rad)
        down = (-math.sin(pitch_rad), cp * math.sin(roll_rad), cp * math.cos(roll_rad))
        weight = self._weight_n
        buoyancy = weight - (wrench[0] * down[0] + wrench[1] * down[1] + wrench[2] * down[2])
        arm = tuple(weight * c - buoyancy * b for c, b in zip(self._com, self._cob, strict=True))
        return (wrench[0], wrench[1], wrench[2],
                wrench[3] + arm[1] * down[2] - arm[2] * down[1],
                wrench[4] + arm[2] * down[0] - arm[0] * down[2],
                wrench[5] + arm[0] * down[1] - arm[1] * down[0])

    def _read(self, stroke_mm: Sequence[float]) -> Submerged:
        level = restoring_wrench(self._model, stroke_mm, self._rho, 0.0, 0.0)
        on_side = restoring_wrench(self._model, stroke_mm, self._rho, math.pi / 2.0, 0.0)
        # d = (0, 0, 1): M = (m_y, -m_x, 0);  d = (0, 1, 0): M = (-m_z, 0, m_x)
        return (float(level[2]), float(-level[4]), float(level[3]), float(-on_side[3]))


def submerged_wrench(submerged: Submerged, down: tuple[float, float, float]) -> Wrench:
    """The submerged wrench (F_z d, m x d) for a down direction d in body axes."""
    fz, mx, my, mz = submerged
    dx, dy, dz = down
    return (fz * dx, fz * dy, fz * dz, my * dz - mz * dy, mz * dx - mx * dz, mx * dy - my * dx)
