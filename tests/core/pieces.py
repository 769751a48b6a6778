"""Estimates for the core's pieces' own tests: a level vehicle, every field overridable."""

from __future__ import annotations

import dataclasses
import math

from autopilot.core.estimation import Estimate


def estimate(t_s: float = 10.0, depth_m: float = 1.0, **overrides: object) -> Estimate:
    """A valid, fresh estimate at `depth_m`, level, at rest, pistons at 50 mm."""
    base = Estimate(
        t_s=t_s, depth_m=depth_m, depth_rate_m_s=0.0, roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0,
        rate_body_rad_s=(0.0, 0.0, 0.0), piston_mm=(50.0, 50.0, 50.0, 50.0),
        pressure_pa=math.nan, surface_pressure_pa=101325.0, depth_valid=True, imu_valid=True,
        depth_age_s=0.0, imu_age_s=0.0,
    )
    return dataclasses.replace(base, **overrides)  # type: ignore[arg-type]
