"""Pre-arm checks one by one, forced arming, and disarmed pistons holding."""

from __future__ import annotations

import math

from autopilot.core.state import Mode, Severity
from autopilot.link_contract import CommandFlags, ImuCalibration, McuStatus
from tests.core.fakes import Rig


def _refusal(rig: Rig) -> tuple[str, list[str]]:
    decision = rig.autopilot.request_arm(True, False)
    assert not decision.accepted
    messages = rig.autopilot.drain_messages()
    assert all(m.severity is Severity.CRITICAL for m in messages)
    return decision.reason, [m.text for m in messages]


def test_healthy_vehicle_arms() -> None:
    rig = Rig()
    rig.run(0.2)
    assert rig.autopilot.request_arm(True, False).accepted
    assert rig.texts() == ["Armed"]
    assert rig.autopilot.status().armed


def test_no_frame_yet_fails_every_sensor_check() -> None:
    rig = Rig()
    reason, texts = _refusal(rig)
    assert reason == "PreArm: MCU link down"
    assert texts == ["PreArm: MCU link down", "PreArm: depth sensor not fresh",
                     "PreArm: IMU not fresh", "PreArm: IMU calibration none below 1",
                     "PreArm: depth nan m not sane"]


def test_mcu_link_lost() -> None:
    rig = Rig()
    rig.run(0.2)
    rig.autopilot.mcu_link_lost()
    rig.autopilot.drain_messages()
    _, texts = _refusal(rig)
    assert texts == ["PreArm: MCU link down", "PreArm: failsafe active: MCU_LINK"]


def test_depth_not_fresh() -> None:
    rig = Rig()
    rig.run(0.2)
    rig.run(1.1, status=McuStatus.BARO_FAULT)
    rig.autopilot.drain_messages()
    _, texts = _refusal(rig)
    assert texts == ["PreArm: depth sensor not fresh", "PreArm: failsafe active: DEPTH"]


def test_imu_not_fresh() -> None:
    rig = Rig()
    rig.run(1.2, status=McuStatus.IMU_FAULT)
    rig.autopilot.drain_messages()
    _, texts = _refusal(rig)
    assert texts == ["PreArm: IMU not fresh", "PreArm: failsafe active: IMU"]


def test_imu_calibration_below_parameter() -> None:
    rig = Rig()
    rig.params.set("ARMING_IMU_CAL", 2)
    rig.run(0.2, imu_calib=ImuCalibration(system=0, gyro=3, accel=1, mag=0))
    _, texts = _refusal(rig)
    assert texts == ["PreArm: IMU calibration gyro 3 accel 1 below 2"]
    rig.params.set("ARMING_IMU_CAL", 1)
    assert rig.autopilot.request_arm(True, False).accepted


def test_inconsistent_parameters() -> None:
    rig = Rig()
    rig.params.set("BATT_CRT_VOLT", 11.0)
    rig.params.set("FS_ATT_ANGLE", 20.0)
    rig.run(0.2)
    _, texts = _refusal(rig)
    assert texts == ["PreArm: parameters: BATT_CRT_VOLT must be below BATT_LOW_VOLT",
                     "PreArm: parameters: FS_ATT_ANGLE must exceed ANGLE_MAX"]


def test_depth_not_sane() -> None:
    rig = Rig()
    rig.run(0.6)  # the surface reference is fitted over the first half second
    for k in range(70):  # the pressure falls as if 0.7 m above the surface: not in water
        rig.depth_m = -0.01 * (k + 1)
        rig.run(0.02)
    rig.run(5.0)
    _, texts = _refusal(rig)
    assert texts == ["PreArm: depth -0.70 m not sane"]


def test_acting_failsafe_refuses_but_warn_only_does_not() -> None:
    rig = Rig()
    rig.run(0.2, leak=True)
    rig.autopilot.drain_messages()
    _, texts = _refusal(rig)
    assert texts == ["PreArm: failsafe active: LEAK"]
    rig.params.set("FS_LEAK_ENABLE", 1)
    rig.run(0.02, leak=True)
    assert rig.autopilot.request_arm(True, False).accepted


def test_force_and_arming_check_zero_skip_the_checks() -> None:
    rig = Rig()
    reason, _ = _refusal(rig)  # no frame yet: every sensor check fails
    assert reason == "PreArm: MCU link down" and not rig.autopilot.status().armed
    assert rig.autopilot.request_arm(True, True).accepted
    assert rig.texts() == ["Armed"] and rig.autopilot.status().armed
    assert not rig.autopilot.request_arm(False, False).accepted, "depth unknown: not unforced"
    assert rig.autopilot.request_arm(False, True).accepted and rig.texts()[-1] == "Disarmed"
    assert _refusal(rig)[0] == reason, "forcing once does not switch the checks off"
    rig.params.set("ARMING_CHECK", 0)
    assert rig.autopilot.request_arm(True, False).accepted
    assert rig.autopilot.status().armed


def test_disarmed_on_the_bench_pistons_hold_where_they_are() -> None:
    rig = Rig()
    rig.params.set("DISARM_FLOAT", 0)  # bench work; in the water, disarmed floats
    result = rig.run(0.2, piston_mm=(12.0, 34.0, 56.0, 78.0))
    assert result.command.flags == CommandFlags.HOLD
    assert result.command.target_mm == (12.0, 34.0, 56.0, 78.0)
    assert rig.autopilot.request_mode(Mode.SURFACE).accepted
    result = rig.run(0.2, piston_mm=(12.0, 34.0, 56.0, 78.0))
    assert result.command.flags == CommandFlags.HOLD, "SURFACE disarmed does not move"
    assert rig.autopilot.request_arm(True, False).accepted
    result = rig.run(0.02)
    assert result.command.flags == CommandFlags.ARMED
    assert result.command.target_mm == (100.0, 100.0, 100.0, 100.0)
    assert rig.autopilot.request_arm(False, False).accepted
    assert rig.texts()[-1] == "Disarmed"
    result = rig.run(0.02, piston_mm=(60.0, 61.0, 62.0, 63.0))
    assert result.command.flags == CommandFlags.HOLD
    assert result.command.target_mm == (60.0, 61.0, 62.0, 63.0)
    hold = rig.autopilot.hold_command()
    assert hold.flags == CommandFlags.HOLD and hold.target_mm == (60.0, 61.0, 62.0, 63.0)


def test_unmeasured_pistons_are_modelled_at_actuator_speed() -> None:
    nan4 = (math.nan,) * 4
    rig = Rig()
    rig.params.set("DISARM_FLOAT", 0)  # the estimate starts at the trim, held
    rig.run(0.2, piston_mm=nan4)
    rig.autopilot.request_arm(True, False)
    rig.autopilot.request_mode(Mode.SURFACE)
    rig.run(0.02, piston_mm=nan4)  # first command: 100 mm, from the trim (~50 mm) estimate
    result = rig.run(1.0, piston_mm=nan4)
    start = rig.autopilot.status().piston_estimated_mm[0] - 4.8 * 1.0
    assert 49.0 < start < 51.0
    assert result.record.est_fl_mm == rig.autopilot.status().piston_estimated_mm[0]


def test_hold_commands_stay_within_the_stroke_when_a_pot_reads_past_an_end_stop() -> None:
    rig = Rig()
    rig.params.set("DISARM_FLOAT", 0)
    result = rig.run(0.2, piston_mm=(100.1, -0.2, 50.0, 100.4))
    assert result.command.flags == CommandFlags.HOLD
    assert result.command.target_mm == (100.0, 0.0, 50.0, 100.0)
    assert rig.autopilot.hold_command().target_mm == (100.0, 0.0, 50.0, 100.0)
