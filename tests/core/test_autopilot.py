"""The Autopilot as the ground-station side sees it: modes, targets, pilot input, surface
pressure, missions, the tick record, and bumpless transfer between modes and controllers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import MissionItem, Mode, Severity, StatusText, SystemState
from autopilot.link_contract import CommandFlags, McuStatus
from autopilot.model.vehicle import load_vehicle
from tests.core.fakes import RHO, SURFACE_PA, Rig


def test_boot_status_before_any_frame() -> None:
    autopilot = Autopilot(load_vehicle(), ParamStore(default_param_specs()))
    status = autopilot.status()
    assert status.system_state is SystemState.BOOT and status.mode is Mode.MANUAL
    assert not status.armed and not status.mcu_link_up and status.failsafes == ()
    assert math.isnan(status.depth_m) and status.battery_remaining_pct == -1
    hold = autopilot.hold_command()
    assert hold.flags == CommandFlags.HOLD and all(45.0 < t < 55.0 for t in hold.target_mm)


def test_notify_queues_outside_messages_in_order() -> None:
    rig = Rig()
    rig.autopilot.notify(StatusText(Severity.WARNING, "parameter file moved aside"))
    rig.run(0.2, leak=True)
    assert rig.texts() == ["parameter file moved aside", "Failsafe: leak detected, disarmed"]
    assert rig.texts() == []


def test_request_mode_refusal_is_reported() -> None:
    rig = Rig()
    rig.run(0.2, status=McuStatus.IMU_FAULT)
    rig.run(1.0, status=McuStatus.IMU_FAULT)
    rig.texts()
    decision = rig.autopilot.request_mode(Mode.STABILIZE)
    assert not decision.accepted and decision.reason == "STABILIZE: IMU not healthy"
    assert rig.texts() == ["Mode change refused: STABILIZE: IMU not healthy"]
    assert rig.autopilot.request_mode(Mode.SURFACE).accepted
    assert rig.autopilot.status().mode is Mode.SURFACE


def test_auto_and_missions() -> None:
    rig = Rig()
    rig.run(0.2)
    assert rig.autopilot.request_mode(Mode.AUTO).reason == "AUTO: arm first"
    items = tuple(MissionItem(seq, 2, 42703, 0, 1, 10.0, 0.0, 0.0, 0.0, 0, 0, -0.5)
                  for seq in range(3))
    assert rig.autopilot.mission_version() == 0
    assert rig.autopilot.replace_mission(items).accepted
    assert rig.autopilot.mission_items() == items and rig.autopilot.mission_version() == 1
    assert rig.autopilot.set_mission_current(2).accepted
    assert rig.autopilot.status().mission_current == 2
    assert rig.autopilot.set_mission_current(3).reason == "no mission item 3 (mission has 3)"
    assert rig.autopilot.start_mission(0).reason == "AUTO: arm first"
    assert rig.autopilot.drain_items_reached() == []


def test_guided_targets_validated() -> None:
    rig = Rig()
    rig.armed_in(Mode.MANUAL)
    assert rig.autopilot.set_guided_target(depth_m=1.0).reason == (
        "targets need GUIDED or ALT_HOLD, not MANUAL")
    rig.autopilot.request_mode(Mode.ALT_HOLD)
    assert rig.autopilot.status().target_depth_m == pytest.approx(1.0, abs=0.01)
    assert rig.autopilot.set_guided_target(roll_rad=0.1).reason == (
        "ALT_HOLD takes a depth target only; use GUIDED")
    assert rig.autopilot.set_guided_target(depth_m=12.0).reason == "depth 12.0 m outside 0..10 m"
    assert not rig.autopilot.set_guided_target(depth_m=math.nan).accepted
    rig.autopilot.request_mode(Mode.GUIDED)
    assert not rig.autopilot.set_guided_target(pitch_rad=math.radians(31.0)).accepted
    assert rig.autopilot.set_guided_target(depth_m=2.0, pitch_rad=0.2).accepted
    status = rig.autopilot.status()
    assert (status.target_depth_m, status.target_roll_rad, status.target_pitch_rad) == (
        2.0, 0.0, 0.2)


def test_recapture_surface_pressure_only_at_the_surface() -> None:
    rig = Rig()
    rig.run(0.2)
    rig.depth_m = 0.05
    rig.run(5.0)
    assert rig.autopilot.recapture_surface_pressure().accepted
    assert rig.autopilot.status().surface_pressure_pa == pytest.approx(
        SURFACE_PA + RHO * 9.80665 * 0.05)
    rig.run(0.6)
    assert rig.autopilot.status().depth_m == pytest.approx(0.0, abs=1e-3)
    for k in range(50):
        rig.depth_m = 0.05 + 0.01 * (k + 1)
        rig.run(0.02)
    rig.run(5.0)
    assert rig.autopilot.recapture_surface_pressure().reason == "not at the surface: depth 0.50 m"
    rig.run(0.02, status=McuStatus.BARO_FAULT)
    assert rig.autopilot.recapture_surface_pressure().reason == "no valid pressure reading"


def test_manual_sticks_drive_the_mixer() -> None:
    rig = Rig()
    rig.armed_in(Mode.MANUAL)
    rig.autopilot.manual_control(0.0, 0.0, 1.0, 0.0)  # full up: all pistons out by half
    trim = rig.autopilot.hold_command()  # pistons are reported at 50 mm
    result = rig.run(0.02)
    np.testing.assert_allclose(result.command.target_mm, [100.0] * 4, atol=0.01)
    rig.autopilot.manual_control(0.0, 0.5, 0.5, 0.0)  # roll right: left pistons out
    result = rig.run(0.02)
    target = np.array(result.command.target_mm)
    np.testing.assert_allclose(target[[0, 1]] - target[[2, 3]], [50.0, 50.0], atol=0.02)
    rig.autopilot.manual_control(math.nan, 0.0, 0.5, 0.0)  # ignored
    assert rig.run(0.02).command.target_mm == result.command.target_mm
    assert trim.flags == CommandFlags.HOLD


def test_stabilize_targets_from_sticks_and_buoyancy_from_z() -> None:
    rig = Rig()
    rig.armed_in(Mode.STABILIZE)
    rig.autopilot.manual_control(-1.0, 0.0, 0.5, 0.0)  # stick back: nose up to ANGLE_MAX
    result = rig.run(0.02)
    assert result.record.target_pitch_rad == pytest.approx(math.radians(30.0))
    assert result.record.depth_out_mm == 0.0 and result.record.depth_p_mm == 0.0
    rig.autopilot.manual_control(0.0, 0.0, 0.0, 0.0)  # full down
    result = rig.run(0.02)
    assert result.record.depth_out_mm == 50.0


def test_bumpless_on_mode_change_and_controller_change() -> None:
    rig = Rig()
    rig.armed_in(Mode.MANUAL)
    rig.autopilot.manual_control(0.3, -0.2, 0.7, 0.0)
    manual = np.array(rig.run(0.5).command.target_mm)
    pistons = tuple(float(x) for x in manual)
    rig.autopilot.request_mode(Mode.ALT_HOLD)
    first = np.array(rig.run(0.02, piston_mm=pistons).command.target_mm)
    np.testing.assert_allclose(first, manual, atol=0.05)
    for kind in (0, 1, 0):
        rig.params.set("CTRL_TYPE", kind)
        now = np.array(rig.run(0.02, piston_mm=pistons).command.target_mm)
        np.testing.assert_allclose(now, manual, atol=0.1)


def test_tick_record_columns_match_row() -> None:
    rig = Rig()
    rig.armed_in(Mode.GUIDED)
    record = rig.run(0.02).record
    columns = TickRecord.columns()
    row = record.row()
    assert len(columns) == len(row) == len(set(columns))
    assert all(isinstance(value, (int, float)) for value in row)
    values = dict(zip(columns, row, strict=True))
    assert values["mode"] == Mode.GUIDED and values["armed"] == 1
    assert values["cmd_flags"] == CommandFlags.ARMED
    assert values["target_depth_m"] == pytest.approx(1.0, abs=0.01)
    for name in ("depth_p_mm", "roll_i_mm", "pitch_d_mm", "want_z_n", "got_m_nm", "alloc_fl_mm",
                 "failsafe_bits", "blocked_roll", "est_fr_mm", "meas_bl_mm"):
        assert name in values


def test_battery_remaining_and_system_state() -> None:
    rig = Rig()
    rig.run(0.2, battery_v=11.25)
    status = rig.autopilot.status()
    assert status.battery_remaining_pct == 50  # 9.9 V empty .. 12.6 V full
    assert status.system_state is SystemState.STANDBY
    rig.run(0.02, leak=True)
    assert rig.autopilot.status().system_state is SystemState.CRITICAL


def test_hover_holds_the_pistons_still_and_resumes_on_drift_or_new_target() -> None:
    rig = Rig()
    rig.params.set("HOVER_BAND", 0.015)
    rig.params.set("HOLD_DBAND", 0.0)  # the latch alone (tests/core/test_quiet_hold.py: steps)
    rig.armed_in(Mode.ALT_HOLD)  # at 1.0 m, level, readings still
    result = rig.run(5.0)
    assert result.record.hovering == 0, "settled for less than HOVER_TIME (8 s)"
    result = rig.run(5.0)
    assert result.record.hovering == 1
    held = result.command.target_mm
    rig.depth_m = 1.012  # drifts, but within HOVER_BAND (15 mm)
    result = rig.run(3.0)
    assert result.record.hovering == 1 and result.command.target_mm == held
    assert result.record.depth_out_mm == 0.0, "the PIDs rest"
    rig.depth_m = 1.02  # beyond the band: control resumes
    result = rig.run(0.5)
    assert result.record.hovering == 0 and result.command.target_mm != held
    rig.depth_m = 1.0
    rig.run(15.0)
    assert rig.run(0.02).record.hovering == 1
    assert rig.autopilot.set_guided_target(depth_m=1.5).accepted
    assert rig.run(0.02).record.hovering == 0
    rig.params.set("HOVER_BAND", 0.0)
    rig.depth_m = 1.5
    rig.run(60.0)
    assert rig.run(0.02).record.hovering == 0, "HOVER_BAND 0 never hovers"


def test_request_hold_answers_every_later_frame_with_hold_where_the_pistons_are() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD, depth_m=1.0)
    armed = rig.run(0.02)
    assert armed.command.flags == CommandFlags.ARMED
    rig.autopilot.request_hold()
    for _ in range(3):
        held = rig.run(0.02, piston_mm=(60.0, 61.0, 62.0, 63.0))
        assert held.command.flags == CommandFlags.HOLD
        assert held.command.target_mm == (60.0, 61.0, 62.0, 63.0)
        record = held.record
        assert record.cmd_flags == int(CommandFlags.HOLD), "the record has what is sent"
        assert (record.cmd_fl_mm, record.cmd_fr_mm) == (60.0, 63.0)
    assert rig.autopilot.status().armed, "holding for a shutdown is not disarming"
