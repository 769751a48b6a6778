"""The parameters as one frozen value: every number the core uses, read from the ParamStore once.

`Settings.build` reads the store by name (the only place in the core that does) and converts
to the units the pieces use: angles in rad, estimator and mission configurations, PID gains,
allocation weights, hover bands, limits, freshness timeouts, failsafe actions and thresholds, and
the parameter combinations that make no sense together (a pre-arm check). `SettingsCache`
rebuilds it only when the store's version moves, so a tick reads plain attributes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.core.arming import ArmingSettings
from autopilot.core.control import PidGains
from autopilot.core.estimation import EstimatorConfig
from autopilot.core.failsafe import WARN_ONLY, Failsafe, FailsafeSettings
from autopilot.core.hardware_checks import FollowConfig
from autopilot.core.health import Freshness
from autopilot.core.heave import HeaveSettings
from autopilot.core.hover import HoverBands
from autopilot.core.mission_items import MissionLimits
from autopilot.core.mission_types import EndAction, MissionConfig
from autopilot.core.params import ControllerType, FailsafeAction, ParamStore
from autopilot.core.positioning import nav_config
from autopilot.core.quiet_hold import QuietHoldSettings
from autopilot.core.setpoints import Limits
from autopilot.core.trim_learning import TrimSettings
from autopilot.model.allocation import AllocationWeights
from autopilot.model.vehicle import VehicleModel

ACTION_PARAM: dict[Failsafe, str] = {  # the parameter holding each failsafe's action
    Failsafe.MCU_LINK: "FS_MCU_ENABLE",
    Failsafe.DEPTH: "FS_DEPTH_ENABLE",
    Failsafe.IMU: "FS_IMU_ENABLE",
    Failsafe.LEAK: "FS_LEAK_ENABLE",
    Failsafe.BATT_LOW: "BATT_FS_LOW_ACT",
    Failsafe.BATT_CRIT: "BATT_FS_CRT_ACT",
    Failsafe.MAX_DEPTH: "FS_MAXD_ENABLE",
    Failsafe.ATTITUDE: "FS_ATT_ENABLE",
    Failsafe.GCS: "FS_GCS_ENABLE",
    Failsafe.DEPTH_STUCK: "FS_DEPTH_ENABLE",
    Failsafe.IMU_STUCK: "FS_IMU_ENABLE",
    Failsafe.PISTON: "FS_PSTN_ENABLE",
    Failsafe.MAX_DEPTH_WARN: "FS_MAXD_ENABLE",  # at most WARN (WARN_ONLY)
}


SANE_ABOVE_SURFACE_M = 0.5


@dataclass(frozen=True, slots=True)
class Settings:
    """Every parameter the core uses, converted, for one ParamStore version.

    Attributes (besides the parts named by their types):
        version: the store's version these were read at.
        surface_depth_m: SURFACE_DEPTH, shallower than this is "at the surface".
        piston_deadband_mm: PSTN_DEADBAND, the minimum-move filter's band.
        battery_empty_v: BATT_CRT_VOLT, 0 % of the battery's charge.
        battery_full_v: BATT_FULL_VOLT, 100 %.
        stuck_s: FS_STUCK_TIME, how long a sensor repeating bit for bit is stuck (0: off).
        follow: FS_PSTN_TIME in the piston-follow check's thresholds.
        disarm_float: DISARM_FLOAT, disarmed every piston goes out (else HOLD).
        trim: TRIM_LEARN, TRIM_TAU, TRIM_MIN_TIME and TRIM_DEPTH_MIN (trim learning).
    """

    version: int
    water_density_kg_m3: float
    estimator: EstimatorConfig
    controller: ControllerType
    gains: tuple[PidGains, PidGains, PidGains]
    weights: AllocationWeights
    mission: MissionConfig
    hover: HoverBands
    quiet_hold: QuietHoldSettings
    heave: HeaveSettings
    limits: Limits
    freshness: Freshness
    failsafes: FailsafeSettings
    arming: ArmingSettings
    surface_depth_m: float
    piston_deadband_mm: float
    battery_empty_v: float
    battery_full_v: float
    stuck_s: float
    follow: FollowConfig
    disarm_float: bool
    trim: TrimSettings

    @classmethod
    def build(cls, params: ParamStore, vehicle: VehicleModel) -> Settings:
        """The settings of the store's current values.

        Args:
            params: the parameter store.
            vehicle: the vehicle model (the piston model's speed).
        """
        value = params.value
        speed_m_s = value("MIS_VSPD_MAX")
        return cls(
            version=params.version(),
            water_density_kg_m3=value("WATER_DENSITY"),
            estimator=EstimatorConfig(
                rho_kg_m3=value("WATER_DENSITY"),
                vz_time_constant_s=value("EST_VZ_TC"),
                depth_rate_limit_m_s=value("FS_DEPTH_RATE"),
                depth_timeout_s=value("FS_DEPTH_TIMEOUT"),
                piston_speed_mm_s=vehicle.actuator.speed_no_load_mm_s,
            ),
            controller=ControllerType(int(value("CTRL_TYPE"))),
            gains=_gains(params),
            weights=AllocationWeights(
                heave=value("ALLOC_W_HEAVE"), roll=value("ALLOC_W_ROLL"),
                pitch=value("ALLOC_W_PITCH"),
            ),
            mission=MissionConfig(
                depth_acceptance_m=value("MIS_DEPTH_ACC"),
                yaw_acceptance_rad=math.radians(value("MIS_YAW_ACC")),
                max_vertical_speed_m_s=speed_m_s if speed_m_s > 0.0 else None,
                yaw_pitch_rad=math.radians(value("MIS_YAW_PITCH")),
                yaw_roll_rad=math.radians(value("MIS_YAW_ROLL")),
                yaw_settle_s=value("MIS_YAW_SETTLE"),
                yaw_gain=value("MIS_YAW_GAIN"),
                end_action=EndAction(int(value("MIS_END_ACTION"))),
                nav=nav_config(params),
                loiter_span_m=value("NAV_LOIT_SPAN"),
            ),
            hover=HoverBands(value("HOVER_BAND"), value("HOVER_ATT_BAND"), value("HOVER_TIME")),
            quiet_hold=QuietHoldSettings(value("HOLD_DBAND"), value("HOLD_HYST"),
                                         value("HOLD_INTERVAL"), value("HOLD_STEP_MAX")),
            heave=HeaveSettings(value("HV_MARGIN"), value("HV_OBS_BW"), value("HV_BW"),
                                value("HV_ATT_SHARE")),
            limits=Limits(
                max_depth_m=value("MAX_DEPTH"),
                angle_max_deg=value("ANGLE_MAX"),
                angle_max_rad=math.radians(value("ANGLE_MAX")),
                depth_speed_max_m_s=value("DEPTH_SPEED_MAX"),
                depth_accel_max_m_s2=value("DEPTH_ACCEL_MAX"),
                angle_rate_max_rad_s=math.radians(value("ANGLE_RATE_MAX")),
            ),
            surface_depth_m=value("SURFACE_DEPTH"),
            piston_deadband_mm=value("PSTN_DEADBAND"),
            freshness=Freshness(value("FS_IMU_TIMEOUT"), value("FS_DEPTH_TIMEOUT")),
            failsafes=failsafe_settings(params),
            arming=ArmingSettings(
                enabled=value("ARMING_CHECK") != 0,
                imu_calibration_min=int(value("ARMING_IMU_CAL")),
                shallowest_m=-value("SURFACE_DEPTH") - SANE_ABOVE_SURFACE_M,
                max_depth_m=value("MAX_DEPTH"),
                problems=tuple(param_problems(params)),
            ),
            battery_empty_v=value("BATT_CRT_VOLT"),
            battery_full_v=value("BATT_FULL_VOLT"),
            stuck_s=value("FS_STUCK_TIME"),
            follow=FollowConfig(window_s=value("FS_PSTN_TIME")),
            disarm_float=value("DISARM_FLOAT") >= 1,
            trim=TrimSettings(value("TRIM_LEARN") >= 1, value("TRIM_TAU"),
                              value("TRIM_MIN_TIME"), value("TRIM_DEPTH_MIN")),
        )


def failsafe_settings(params: ParamStore) -> FailsafeSettings:
    """The failsafes' part of the settings."""
    value = params.value
    return FailsafeSettings(
        actions={f: _action(f, value(name)) for f, name in ACTION_PARAM.items()},
        battery_low_v=value("BATT_LOW_VOLT"),
        battery_critical_v=value("BATT_CRT_VOLT"),
        battery_timer_s=value("BATT_LOW_TIMER"),
        max_depth_m=value("MAX_DEPTH"),
        max_depth_time_s=value("FS_MAXD_TIME"),
        attitude_limit_rad=math.radians(value("FS_ATT_ANGLE")),
        attitude_time_s=value("FS_ATT_TIME"),
        gcs_timeout_s=value("FS_GCS_TIMEOUT"),
        max_depth_warn_m=value("FS_MAXD_WARN"),
        repeat_s=value("FS_REPEAT_S"),
    )


def _action(failsafe: Failsafe, value: float) -> FailsafeAction:
    action = FailsafeAction(int(value))
    return min(action, FailsafeAction.WARN) if failsafe in WARN_ONLY else action


def mission_limits(value: Callable[[str], float | None]) -> MissionLimits:
    """The upload limits with MAX_DEPTH and ANGLE_MAX read through `value` (None: the default),
    for the protocol and the runtime, which see the parameters through `ParamAccess`."""
    default = MissionLimits()
    depth, angle = value("MAX_DEPTH"), value("ANGLE_MAX")
    return MissionLimits(max_depth_m=default.max_depth_m if depth is None else depth,
                         max_angle_deg=default.max_angle_deg if angle is None else angle)


def param_problems(params: ParamStore) -> list[str]:
    """Combinations of individually valid parameters that do not make sense together."""
    value = params.value
    problems: list[str] = []
    low_v, critical_v = value("BATT_LOW_VOLT"), value("BATT_CRT_VOLT")
    if low_v > 0.0 and critical_v > 0.0 and critical_v >= low_v:
        problems.append("BATT_CRT_VOLT must be below BATT_LOW_VOLT")
    if value("BATT_FULL_VOLT") <= max(low_v, critical_v):
        problems.append("BATT_FULL_VOLT must exceed the battery thresholds")
    if value("FS_ATT_ANGLE") <= value("ANGLE_MAX"):
        problems.append("FS_ATT_ANGLE must exceed ANGLE_MAX")
    if value("SURFACE_DEPTH") >= value("MAX_DEPTH"):
        problems.append("SURFACE_DEPTH must be below MAX_DEPTH")
    if 0.0 < value("HOVER_BAND") <= value("HOLD_DBAND"):
        problems.append("HOLD_DBAND must be below HOVER_BAND (the hold ends beyond it)")
    return problems


def _gains(params: ParamStore) -> tuple[PidGains, PidGains, PidGains]:
    value = params.value
    gains = [
        PidGains(value(f"{axis}_P"), value(f"{axis}_I"), value(f"{axis}_D"),
                 value(f"{axis}_IMAX"), value(f"{axis}_FLTD"), deadband)
        for axis, deadband in (("DEPTH", value("DEPTH_DEADBAND")), ("ROLL", 0.0),
                               ("PITCH", 0.0))
    ]
    return (gains[0], gains[1], gains[2])


class SettingsCache:
    """The settings of a store, rebuilt when (and only when) its version changes.

    Args:
        params: the parameter store.
        vehicle: the vehicle model.
    """

    def __init__(self, params: ParamStore, vehicle: VehicleModel) -> None:
        self._params = params
        self._vehicle = vehicle
        self._settings = Settings.build(params, vehicle)

    def current(self) -> Settings:
        """The settings of the store's values now."""
        if self._settings.version != self._params.version():
            self._settings = Settings.build(self._params, self._vehicle)
        return self._settings
