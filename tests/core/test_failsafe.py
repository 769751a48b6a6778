"""Each failsafe: its trigger, its action, its message, acting once, and its clearing."""

from __future__ import annotations

import dataclasses
import math

import pytest

from autopilot.core.failsafe import Failsafe, FailsafeInputs, FailsafeMonitor
from autopilot.core.health import Health
from autopilot.core.params import FailsafeAction, ParamStore, default_param_specs
from autopilot.core.settings import failsafe_settings
from autopilot.core.state import Mode, Severity
from autopilot.link_contract import CommandFlags, McuStatus
from tests.core.fakes import RHO, SURFACE_PA, Rig

GRAVITY = 9.80665


def _bits(*failsafes: Failsafe) -> int:
    return sum(1 << f.value for f in failsafes)


def test_leak_surfaces_once_and_clears_when_dry() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    result = rig.run(0.02, leak=True)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.autopilot.status().failsafes == ("LEAK",)
    assert result.record.failsafe_bits == _bits(Failsafe.LEAK)
    messages = rig.autopilot.drain_messages()
    assert [(m.severity, m.text) for m in messages] == [
        (Severity.CRITICAL, "Failsafe: leak detected, surfacing")
    ]
    assert result.command.target_mm == (100.0, 100.0, 100.0, 100.0)
    assert result.command.flags == CommandFlags.ARMED
    # acts once: the operator may take over while it lasts
    assert rig.autopilot.request_mode(Mode.ALT_HOLD).accepted
    rig.run(2.0, leak=True)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD
    assert rig.texts() == []
    result = rig.run(0.02, leak=False)
    assert rig.texts() == ["Failsafe cleared: leak detected"]
    assert rig.autopilot.status().failsafes == ()
    assert result.record.failsafe_bits == 0


def test_depth_sensor_fault_surfaces_after_timeout() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.run(0.98, status=McuStatus.BARO_FAULT)  # 49 ticks: 0.98 s old, timeout 1.0 s
    assert rig.autopilot.status().failsafes == ()
    rig.run(0.04, status=McuStatus.BARO_FAULT)
    assert rig.autopilot.status().failsafes == ("DEPTH",)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: depth sensor bad, surfacing"]
    assert not rig.autopilot.request_mode(Mode.ALT_HOLD).accepted
    rig.run(0.02)
    assert rig.texts() == ["Mode change refused: ALT_HOLD: depth sensor not healthy",
                           "Failsafe cleared: depth sensor bad"]


def test_implausible_depth_jump_counts_as_bad_depth() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    jump_pa = SURFACE_PA + RHO * GRAVITY * 8.0  # 1 m -> 8 m: 350 m/s, and 3.5 m/s over 2 s
    result = rig.run(0.5, pressure_pa=jump_pa)
    assert result.record.depth_valid == 0
    assert math.isclose(rig.autopilot.status().depth_m, 1.0, abs_tol=0.005), "held"
    rig.run(0.54, pressure_pa=jump_pa)
    assert rig.autopilot.status().failsafes == ("DEPTH",)
    assert rig.texts() == ["Failsafe: depth sensor bad, surfacing"]
    # after twice the timeout the next in-span reading is trusted again, and the failsafe clears
    rig.run(0.9, pressure_pa=jump_pa)
    assert rig.autopilot.status().failsafes == ("DEPTH",)
    rig.run(0.1, pressure_pa=jump_pa)
    assert rig.autopilot.status().failsafes == ()
    assert math.isclose(rig.autopilot.status().depth_m, 8.0, rel_tol=1e-9)


@pytest.mark.parametrize("status", [McuStatus.IMU_FAULT, McuStatus.NONE])
def test_imu_stale_surfaces(status: McuStatus) -> None:
    rig = Rig()
    rig.armed_in(Mode.GUIDED)
    bad = {"status": status} if status else {"quat_wxyz": (math.nan, 0.0, 0.0, 0.0)}
    rig.run(1.04, **bad)
    assert rig.autopilot.status().failsafes == ("IMU",)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: IMU stale, surfacing"]
    rig.run(0.02)
    assert rig.texts() == ["Failsafe cleared: IMU stale"]


def test_low_battery_warns_after_its_timer_and_clears_after_it() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.run(9.9, battery_v=10.4)
    assert rig.autopilot.status().failsafes == ()
    rig.run(0.2, battery_v=10.4)
    assert rig.autopilot.status().failsafes == ("BATT_LOW",)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD, "warn only by default"
    messages = rig.autopilot.drain_messages()
    assert [(m.severity, m.text) for m in messages] == [
        (Severity.WARNING, "Failsafe: battery low, warning")
    ]
    rig.run(5.0, battery_v=11.0)
    assert rig.autopilot.status().failsafes == ("BATT_LOW",)
    rig.run(5.1, battery_v=11.0)
    assert rig.texts() == ["Failsafe cleared: battery low"]


def test_critical_battery_surfaces() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.run(10.1, battery_v=9.5)
    assert rig.autopilot.status().failsafes == ("BATT_LOW", "BATT_CRIT")
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: battery low, warning",
                           "Failsafe: battery critical, surfacing"]


def test_max_depth_surfaces() -> None:
    rig = Rig()
    rig.params.set("FS_MAXD_WARN", 0.0)  # the critical level alone
    rig.armed_in(Mode.ALT_HOLD, depth_m=9.9)
    for _ in range(30):  # 0.5 m/s, plausible
        rig.depth_m += 0.01
        rig.run(0.02)
    rig.run(3.0)
    assert rig.autopilot.status().failsafes == ("MAX_DEPTH",)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: max depth exceeded, surfacing"]
    for _ in range(30):
        rig.depth_m -= 0.01
        rig.run(0.02)
    rig.run(5.0)
    assert rig.texts() == ["Failsafe cleared: max depth exceeded"]


def _inputs(t_s: float, **changes: object) -> FailsafeInputs:
    base = FailsafeInputs(t_s=t_s, armed=True, mode=Mode.ALT_HOLD,
                          health=Health(imu_fresh=True, depth_fresh=True, mcu_link_up=True),
                          depth_m=1.0, roll_rad=0.0,
                          pitch_rad=0.0, imu_valid=True, leak=False, battery_v=12.0,
                          gcs_heartbeat_t_s=None)
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def test_delayed_cause_must_persist_to_trigger_and_be_absent_to_clear() -> None:
    params = ParamStore(default_param_specs())
    params.set("FS_MAXD_TIME", 2.0)
    params.set("FS_MAXD_WARN", 0.0)
    settings = failsafe_settings(params)
    monitor = FailsafeMonitor()
    assert monitor.update(_inputs(0.0, depth_m=10.5), settings) == []
    assert monitor.update(_inputs(1.0, depth_m=9.5), settings) == [], "a blip resets the timer"
    assert monitor.update(_inputs(1.5, depth_m=10.5), settings) == []
    assert monitor.update(_inputs(3.4, depth_m=10.5), settings) == []
    (event,) = monitor.update(_inputs(3.5, depth_m=10.5), settings)
    assert event.failsafe is Failsafe.MAX_DEPTH and event.triggered
    assert event.action is FailsafeAction.SURFACE
    assert monitor.bits() == 1 << Failsafe.MAX_DEPTH.value
    assert monitor.update(_inputs(4.0, depth_m=10.5), settings) == [], "acts once"
    assert monitor.update(_inputs(5.0, depth_m=9.0), settings) == []
    assert monitor.update(_inputs(6.9, depth_m=9.0), settings) == []
    (cleared,) = monitor.update(_inputs(7.0, depth_m=9.0), settings)
    assert not cleared.triggered and cleared.message.text == "Failsafe cleared: max depth exceeded"
    assert monitor.active() == ()


def test_attitude_beyond_limit_for_too_long() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.run(4.9, roll_rad=math.radians(50.0))
    assert rig.autopilot.status().failsafes == ()
    rig.run(0.2, roll_rad=math.radians(50.0))
    assert rig.autopilot.status().failsafes == ("ATTITUDE",)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: attitude beyond limit, surfacing"]
    rig.run(5.1, pitch_rad=math.radians(10.0))
    assert rig.texts() == ["Failsafe cleared: attitude beyond limit"]


def test_gcs_loss_holds_depth_in_a_pilot_mode_only() -> None:
    rig = Rig()
    rig.armed_in(Mode.STABILIZE)
    rig.run(10.0)
    assert rig.autopilot.status().failsafes == (), "never fires before a first heartbeat"
    rig.autopilot.gcs_heartbeat()
    rig.run(5.0)
    assert rig.autopilot.status().failsafes == ()
    rig.run(0.04)
    assert rig.autopilot.status().failsafes == ("GCS",)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD
    assert rig.texts() == ["Failsafe: GCS heartbeat lost, holding depth"]
    rig.run(10.0)
    assert rig.autopilot.status().failsafes == ("GCS",), "clears only when heartbeats return"
    rig.autopilot.gcs_heartbeat()
    rig.run(0.02)
    assert rig.texts() == ["Failsafe cleared: GCS heartbeat lost"]


def test_gcs_loss_in_alt_hold_does_nothing() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.autopilot.gcs_heartbeat()
    rig.run(20.0)
    assert rig.autopilot.status().failsafes == ()


def test_hold_depth_without_a_depth_sensor_surfaces_instead() -> None:
    rig = Rig()
    rig.params.set("FS_DEPTH_ENABLE", FailsafeAction.WARN)
    rig.params.set("FS_LEAK_ENABLE", FailsafeAction.HOLD_DEPTH)
    rig.armed_in(Mode.MANUAL)
    rig.run(1.1, status=McuStatus.BARO_FAULT)
    rig.run(0.02, status=McuStatus.BARO_FAULT, leak=True)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == [
        "Failsafe: depth sensor bad, warning",
        "Failsafe: leak detected, holding depth",
        "ALT_HOLD: depth sensor not healthy: surfacing instead",
    ]


def test_mcu_link_lost_surfaces_and_clears_with_the_next_frame() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.autopilot.mcu_link_lost()
    assert rig.autopilot.status().failsafes == ("MCU_LINK",)
    assert not rig.autopilot.status().mcu_link_up
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: MCU link lost, surfacing"]
    rig.autopilot.mcu_link_restored()
    result = rig.run(0.02)
    assert rig.texts() == ["Failsafe cleared: MCU link lost"]
    assert result.command.target_mm == (100.0, 100.0, 100.0, 100.0)


def test_failsafe_while_disarmed_only_warns() -> None:
    rig = Rig()
    rig.run(0.2)
    rig.run(0.02, leak=True)
    assert rig.autopilot.status().mode is Mode.MANUAL
    assert rig.autopilot.status().failsafes == ("LEAK",)
    assert rig.texts() == ["Failsafe: leak detected, disarmed"]


def test_disabled_failsafe_never_triggers_and_disabling_clears() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD)
    rig.run(0.02, leak=True)
    rig.params.set("FS_LEAK_ENABLE", FailsafeAction.DISABLED)
    rig.run(0.02, leak=True)
    assert rig.autopilot.status().failsafes == ()
    assert rig.texts()[-1] == "Failsafe cleared: leak detected"
    rig.run(1.0, leak=True)
    assert rig.texts() == []
