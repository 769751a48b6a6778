"""Settings (read once per ParamStore version, converted) and health (freshness judged once)."""

from __future__ import annotations

import math

from autopilot.core.failsafe import Failsafe
from autopilot.core.health import Freshness, McuLinkState, assess, fresh
from autopilot.core.mission import EndAction
from autopilot.core.params import ControllerType, FailsafeAction, ParamStore, default_param_specs
from autopilot.core.settings import Settings, SettingsCache
from autopilot.model.vehicle import load_vehicle
from tests.core.pieces import estimate

VEHICLE = load_vehicle()


def test_settings_convert_the_parameters_to_the_pieces_units() -> None:
    params = ParamStore(default_param_specs())
    params.set("ANGLE_MAX", 20.0)
    params.set("MIS_VSPD_MAX", 0.0)
    params.set("MIS_END_ACTION", 0)
    params.set("FS_LEAK_ENABLE", FailsafeAction.WARN)
    params.set("CTRL_TYPE", ControllerType.PAPER_MIXER)
    settings = Settings.build(params, VEHICLE)
    assert settings.limits.angle_max_deg == 20.0
    assert settings.limits.angle_max_rad == math.radians(20.0)
    assert settings.mission.max_vertical_speed_m_s is None, "0 is no limit"
    assert settings.mission.end_action is EndAction.HOLD_DEPTH
    assert settings.failsafes.actions[Failsafe.LEAK] is FailsafeAction.WARN
    assert settings.controller is ControllerType.PAPER_MIXER
    assert settings.estimator.piston_speed_mm_s == VEHICLE.actuator.speed_no_load_mm_s
    assert settings.gains[0].kp == params.value("DEPTH_P")
    assert settings.arming.problems == ()
    params.set("FS_ATT_ANGLE", 15.0)
    problems = Settings.build(params, VEHICLE).arming.problems
    assert problems == ("FS_ATT_ANGLE must exceed ANGLE_MAX",)


def test_the_cache_rebuilds_only_when_the_store_changes() -> None:
    params = ParamStore(default_param_specs())
    cache = SettingsCache(params, VEHICLE)
    first = cache.current()
    assert cache.current() is first, "same version: the same value"
    params.set("HOVER_TIME", 3.0)
    second = cache.current()
    assert second is not first and second.hover.time_s == 3.0
    assert second.version == params.version()


def test_freshness_is_one_rule_and_no_estimate_is_nothing_fresh() -> None:
    assert fresh(0.5, 0.5) and not fresh(0.51, 0.5)
    limits = Freshness(imu_timeout_s=0.3, depth_timeout_s=0.5)
    health = assess(estimate(imu_age_s=0.31, depth_age_s=0.5), True, limits)
    assert (health.imu_fresh, health.depth_fresh, health.mcu_link_up) == (False, True, True)
    none = assess(None, False, limits)
    assert (none.imu_fresh, none.depth_fresh, none.mcu_link_up) == (False, False, False)


def test_the_mcu_link_is_up_from_a_frame_until_the_watchdog_says_otherwise() -> None:
    link = McuLinkState()
    assert not link.up, "no frame yet"
    link.frame_arrived()
    assert link.up
    link.lost()
    assert not link.up
    link.restored()
    assert link.up
    link.lost()
    link.frame_arrived()
    assert link.up, "a frame is the link"
