"""Frames and values passed between the layers.

These are the contracts between the MCU link (protocol), the control core and the SITL MCU
emulator: everything crosses a layer boundary as one of these frozen dataclasses. SI units,
unit in every name; body frame FRD, world frame NED (DESIGN.md section 4). Piston order is
always FL, BL, BR, FR; extension in mm, 0 = retracted (least buoyancy), 100 = fully out.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

PISTON_NAMES: tuple[str, str, str, str] = ("FL", "BL", "BR", "FR")

Quad = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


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


class Mode(enum.IntEnum):
    """Flight modes, numbered as ArduSub's custom_mode where the meaning matches (DESIGN.md 6)."""

    STABILIZE = 0  # roll and pitch held, buoyancy from the operator
    ALT_HOLD = 2  # depth, roll and pitch held at targets
    AUTO = 3  # setpoint mission
    GUIDED = 4  # targets set live by a ground station
    SURFACE = 9  # all pistons out, open loop; works with every sensor dead
    MANUAL = 19  # pistons straight from the operator


class SystemState(enum.IntEnum):
    """The vehicle's state as MAVLink's MAV_STATE numbers it (HEARTBEAT.system_status)."""

    BOOT = 1
    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5
    EMERGENCY = 6


class Severity(enum.IntEnum):
    """STATUSTEXT severities, MAVLink's MAV_SEVERITY numbers."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


@dataclass(frozen=True, slots=True)
class Decision:
    """The core's answer to a request: accepted, or refused with a reason a person can read."""

    accepted: bool
    reason: str = ""


@dataclass(frozen=True, slots=True)
class StatusText:
    """A message for the operator (sent as STATUSTEXT, also logged). At most 50 characters
    fit in one STATUSTEXT; longer texts are split by the protocol layer."""

    severity: Severity
    text: str


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item as MISSION_ITEM_INT carries it (mission_type 0 only).

    x and y are latitude and longitude in degE7 (0 for setpoint items); z is the altitude in m
    (for setpoint items z = -depth).
    """

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """What the ground-station side reports: a snapshot after the latest tick.

    Angles in rad, depth positive down in m, depth_rate_m_s positive when descending.
    Piston tuples are FL, BL, BR, FR in mm; NaN where unknown.
    """

    time_s: float
    mode: Mode
    armed: bool
    system_state: SystemState
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rate_body_rad_s: Vec3
    depth_m: float
    depth_rate_m_s: float
    target_depth_m: float | None
    target_roll_rad: float | None
    target_pitch_rad: float | None
    piston_measured_mm: Quad
    piston_estimated_mm: Quad
    piston_command_mm: Quad
    pressure_pa: float
    surface_pressure_pa: float
    temperature_c: float
    battery_v: float
    battery_remaining_pct: int
    leak: bool
    mcu_link_up: bool
    imu_healthy: bool
    baro_healthy: bool
    imu_calib: ImuCalibration | None
    failsafes: tuple[str, ...]
    mission_current: int
    mission_paused: bool = False
    """A mission is paused (DO_PAUSE_CONTINUE 0): it resumes at `mission_current`."""
