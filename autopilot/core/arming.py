"""Pre-arm checks: each failed check gives its own reason ("PreArm: ..." in a STATUSTEXT).

Checks, in order: the MCU link is up; the depth and IMU samples are fresh (younger than
FS_DEPTH_TIMEOUT and FS_IMU_TIMEOUT, `autopilot.core.health`); the BNO055's gyro and
accelerometer calibration are at least ARMING_IMU_CAL; the parameters are consistent with each
other (`autopilot.core.settings.param_problems`); the depth reading is sane (between
-SURFACE_DEPTH - 0.5 m and MAX_DEPTH); no failsafe that holds depth or surfaces is active.
ARMING_CHECK = 0 skips them all, as does a forced arm.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.core.health import Health
from autopilot.link_contract import ImuCalibration


@dataclass(frozen=True, slots=True)
class ArmingSettings:
    """What the pre-arm checks judge against.

    Attributes:
        enabled: ARMING_CHECK is not 0.
        imu_calibration_min: ARMING_IMU_CAL, the least gyro and accelerometer calibration.
        shallowest_m: the shallowest sane depth reading (-SURFACE_DEPTH - 0.5 m).
        max_depth_m: the deepest sane depth reading (MAX_DEPTH).
        problems: parameter combinations that make no sense together.
    """

    enabled: bool
    imu_calibration_min: int
    shallowest_m: float
    max_depth_m: float
    problems: tuple[str, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class ArmingInputs:
    """The facts the checks judge.

    Attributes:
        health: the sensors' freshness and the MCU link.
        imu_calib: the latest calibration status, None before the first frame.
        depth_m: depth estimate, m.
        acting_failsafes: names of active failsafes whose action holds depth or surfaces.
    """

    health: Health
    imu_calib: ImuCalibration | None
    depth_m: float
    acting_failsafes: tuple[str, ...]


def prearm_failures(inputs: ArmingInputs, settings: ArmingSettings) -> list[str]:
    """Every failed pre-arm check's reason, in check order (empty: may arm).

    Args:
        inputs: the facts.
        settings: the checks' limits.

    Returns:
        Reasons, each a short sentence for a STATUSTEXT.
    """
    if not settings.enabled:
        return []
    failures: list[str] = []
    if not inputs.health.mcu_link_up:
        failures.append("MCU link down")
    if not inputs.health.depth_fresh:
        failures.append("depth sensor not fresh")
    if not inputs.health.imu_fresh:
        failures.append("IMU not fresh")
    minimum = settings.imu_calibration_min
    calib = inputs.imu_calib
    if calib is None or min(calib.gyro, calib.accel) < minimum:
        have = "none" if calib is None else f"gyro {calib.gyro} accel {calib.accel}"
        failures.append(f"IMU calibration {have} below {minimum}")
    failures.extend(f"parameters: {problem}" for problem in settings.problems)
    if not settings.shallowest_m <= inputs.depth_m <= settings.max_depth_m:
        failures.append(f"depth {inputs.depth_m:.2f} m not sane")
    failures.extend(f"failsafe active: {name}" for name in inputs.acting_failsafes)
    return failures
