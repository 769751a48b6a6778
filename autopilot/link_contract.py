"""The MCU link's contract: the values the microcontroller and the autopilot exchange.

These are what the serial protocol (`autopilot.protocol.mcu_link`, the dialect) carries and what
the MCU firmware, its emulator (`sitl.mcu_emulator`) and the simulated sensors produce: the
simulated microcontroller is built from these, never from the controller's own types. It imports
nothing from the project, so the control core, the protocol layer and `sitl` may all use it.

SI units, unit in every name; body frame FRD, world frame NED (DESIGN.md section 4). Piston order
is always FL, BL, BR, FR; extension in mm, 0 = retracted (least buoyancy), 100 = fully out.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

Quad = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]

PISTON_NAMES: tuple[str, str, str, str] = ("FL", "BL", "BR", "FR")
"""The pistons in link order."""


class McuStatus(enum.IntFlag):
    """Status bits the microcontroller reports in every sensor frame."""

    NONE = 0
    WATCHDOG_SURFACING = 1  # no valid command for 500 ms: all pistons driven to full extension
    IMU_FAULT = 2  # BNO055 not answering; attitude fields are not to be trusted
    BARO_FAULT = 4  # Bar30 not answering; pressure and temperature are not to be trusted
    PISTON_STALL = 8  # a piston did not move while commanded to (stall detector)


class CommandFlags(enum.IntFlag):
    """Flags the daemon sends in every command frame."""

    NONE = 0
    ARMED = 1  # the autopilot is armed; targets are live
    HOLD = 2  # stop the piston motors where they are and ignore the targets


@dataclass(frozen=True, slots=True)
class ImuCalibration:
    """BNO055 CALIB_STAT fields, each 0 (uncalibrated) to 3 (fully calibrated)."""

    system: int
    gyro: int
    accel: int
    mag: int


@dataclass(frozen=True, slots=True)
class SensorFrame:
    """One sensor frame from the MCU, sent every 20 ms tick.

    Attributes:
        tick: MCU tick counter (50 Hz), increases by one per frame.
        mcu_time_us: MCU time of the sample, microseconds since MCU boot.
        quat_wxyz: BNO055 fused attitude, NED-from-FRD unit quaternion (w, x, y, z).
        rate_body_rad_s: body angular rates (p, q, r) in rad/s, FRD.
        imu_calib: BNO055 calibration status.
        pressure_pa: Bar30 absolute pressure in Pa.
        temperature_c: Bar30 water temperature in degrees Celsius.
        piston_mm: measured piston extensions in mm (FL, BL, BR, FR); NaN where no
            potentiometer is wired.
        battery_v: battery voltage in V.
        leak: True when the leak sensor is wet.
        status: McuStatus bits.
    """

    tick: int
    mcu_time_us: int
    quat_wxyz: Quad
    rate_body_rad_s: Vec3
    imu_calib: ImuCalibration
    pressure_pa: float
    temperature_c: float
    piston_mm: Quad
    battery_v: float
    leak: bool
    status: McuStatus


@dataclass(frozen=True, slots=True)
class PistonCommand:
    """One command frame to the MCU, the answer to the sensor frame of the same tick.

    Attributes:
        tick: the tick of the sensor frame this answers.
        target_mm: piston targets in mm (FL, BL, BR, FR), each within the stroke.
        flags: CommandFlags bits.
    """

    tick: int
    target_mm: Quad
    flags: CommandFlags
