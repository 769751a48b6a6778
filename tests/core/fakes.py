"""Sensor frames for core tests: a level vehicle at a chosen depth, every field overridable."""

from __future__ import annotations

import dataclasses
import math

from autopilot.core.autopilot import Autopilot, TickResult
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import Mode
from autopilot.link_contract import ImuCalibration, McuStatus, SensorFrame
from autopilot.model.hydrostatics import GRAVITY_M_S2
from autopilot.model.vehicle import load_vehicle

SURFACE_PA = 101325.0
RHO = 997.0
TICK_US = 20_000


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float = 0.0) -> tuple[
        float, float, float, float]:
    """ZYX Euler angles to a NED-from-FRD quaternion (w, x, y, z)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def frame(tick: int, depth_m: float = 0.0, roll_rad: float = 0.0, pitch_rad: float = 0.0,
          **overrides: object) -> SensorFrame:
    """A healthy frame at `tick` (20 ms apart) for a vehicle at `depth_m`, level unless told.

    Live sensors are noisy, and the stuck-sensor check knows it: the temperature and the yaw
    rate dither by one step from tick to tick (which nothing the core controls depends on), so
    that the frames of a still vehicle are not those of a frozen Bar30 or BNO055."""
    dither = tick % 2
    base = SensorFrame(
        tick=tick, mcu_time_us=tick * TICK_US, quat_wxyz=quat_from_euler(roll_rad, pitch_rad),
        rate_body_rad_s=(0.0, 0.0, 1e-6 * dither), imu_calib=ImuCalibration(3, 3, 3, 3),
        pressure_pa=SURFACE_PA + RHO * GRAVITY_M_S2 * depth_m, temperature_c=20.0 + 0.01 * dither,
        piston_mm=(50.0, 50.0, 50.0, 50.0), battery_v=12.0, leak=False, status=McuStatus.NONE,
    )
    return dataclasses.replace(base, **overrides)  # type: ignore[arg-type]


class Rig:
    """An Autopilot fed frames on a simulated 50 Hz clock.

    Its pistons never move (`piston_mm` is whatever the test gives), which the piston-follow
    check would rightly call jammed, so that check is off here (FS_PSTN_TIME 0);
    tests/core/test_hardware_checks.py and the closed-loop fault tests cover it.
    """

    def __init__(self, params: ParamStore | None = None) -> None:
        self.params = params or ParamStore(default_param_specs())
        self.params.set("FS_PSTN_TIME", 0.0)
        self.autopilot = Autopilot(load_vehicle(), self.params)
        self.tick = 0
        self.depth_m = 0.0

    @property
    def t_s(self) -> float:
        return self.tick * TICK_US * 1e-6

    def run(self, seconds: float, **frame_fields: object) -> TickResult:
        """Feed frames for `seconds`; returns the last tick's result."""
        result = None
        for _ in range(max(1, round(seconds / (TICK_US * 1e-6)))):
            fields = {"depth_m": self.depth_m, **frame_fields}
            result = self.autopilot.tick(frame(self.tick, **fields))  # type: ignore[arg-type]
            self.tick += 1
        assert result is not None
        return result

    def armed_in(self, mode: Mode, depth_m: float = 1.0) -> None:
        """Boot at the surface (its zero is fitted over the first half second), descend the
        readings to `depth_m` (0.5 m/s), let the depth filter settle, arm and enter `mode`."""
        self.run(0.6)
        steps = max(1, round(abs(depth_m) / 0.01))
        for k in range(1, steps + 1):
            self.depth_m = depth_m * k / steps
            self.run(0.02)
        self.run(5.0)
        assert self.autopilot.request_arm(True, False).accepted
        assert self.autopilot.request_mode(mode).accepted
        self.run(0.1)
        self.autopilot.drain_messages()

    def texts(self) -> list[str]:
        return [m.text for m in self.autopilot.drain_messages()]
