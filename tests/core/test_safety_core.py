"""docs/safety.md in the core: disarmed floats, no disarm under water unless forced, two depth
levels with persistence, failsafe messages repeated while active, an MCU reboot accepted and
said, a frozen sensor and a piston that does not follow each answered and cleared."""

from __future__ import annotations

import math

from autopilot.core.state import Mode
from autopilot.link_contract import CommandFlags
from tests.core.fakes import Rig


def test_disarmed_the_pistons_go_all_out_with_no_flags() -> None:
    rig = Rig()
    result = rig.run(0.2, piston_mm=(12.0, 34.0, 56.0, 78.0))
    assert result.command.flags == CommandFlags.NONE
    assert result.command.target_mm == (100.0, 100.0, 100.0, 100.0)
    assert rig.autopilot.request_arm(True, False).accepted
    assert rig.run(0.1).command.flags == CommandFlags.ARMED
    assert rig.autopilot.request_arm(False, False).accepted, "at the surface: allowed"
    result = rig.run(0.1)
    assert result.command.target_mm == (100.0, 100.0, 100.0, 100.0)
    assert result.command.flags == CommandFlags.NONE


def test_disarm_under_water_is_refused_unless_forced() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD, depth_m=3.2)
    decision = rig.autopilot.request_arm(False, False)
    assert not decision.accepted
    assert decision.reason == "Disarm refused: 3.2 m deep; SURFACE or force"
    assert rig.texts() == ["Disarm refused: 3.2 m deep; SURFACE or force"]
    assert rig.autopilot.status().armed and rig.autopilot.status().mode is Mode.ALT_HOLD
    assert rig.autopilot.request_arm(False, True).accepted, "forced"
    assert not rig.autopilot.status().armed
    assert rig.run(0.1).command.target_mm == (100.0, 100.0, 100.0, 100.0), "it floats up"


def test_disarm_with_the_depth_unknown_is_refused_unless_forced() -> None:
    rig = Rig()
    rig.armed_in(Mode.MANUAL, depth_m=0.0)
    rig.run(2.0, pressure_pa=math.nan)
    decision = rig.autopilot.request_arm(False, False)
    assert decision.reason == "Disarm refused: depth unknown; SURFACE or force"
    assert rig.autopilot.request_arm(False, True).accepted


def test_warning_depth_then_critical_depth_each_after_its_persistence() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD, depth_m=7.9)
    for _ in range(20):  # to 8.1 m at 0.5 m/s
        rig.depth_m += 0.01
        rig.run(0.02)
    rig.run(1.9)
    assert rig.autopilot.status().failsafes == (), "2 s of persistence"
    rig.run(0.2)
    assert rig.autopilot.status().failsafes == ("MAX_DEPTH_WARN",)
    assert rig.autopilot.status().mode is Mode.ALT_HOLD, "a warning only"
    assert rig.texts() == ["Failsafe: warning depth exceeded, warning"]
    rig.depth_m = 8.1
    for _ in range(200):  # on to 10.1 m
        rig.depth_m += 0.01
        rig.run(0.02)
    rig.run(2.1)
    assert rig.autopilot.status().failsafes == ("MAX_DEPTH", "MAX_DEPTH_WARN")
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert "Failsafe: max depth exceeded, surfacing" in rig.texts()
    for _ in range(400):
        rig.depth_m -= 0.01
        rig.run(0.02)
    rig.run(2.1)
    assert rig.autopilot.status().failsafes == ()
    assert rig.texts()[-2:] == ["Failsafe cleared: max depth exceeded",
                                "Failsafe cleared: warning depth exceeded"]


def test_an_active_failsafe_repeats_its_message_every_fs_repeat_s_until_it_clears() -> None:
    rig = Rig()
    rig.params.set("FS_REPEAT_S", 5.0)  # a quarter of the default 20 s: the same periods, sooner
    rig.armed_in(Mode.ALT_HOLD, depth_m=1.0)
    rig.run(16.25, leak=True)
    assert rig.texts() == ["Failsafe: leak detected, surfacing"] * 4  # at 0, 5, 10, 15 s
    rig.run(1.0, leak=False)
    rig.run(15.0)
    assert rig.texts() == ["Failsafe cleared: leak detected"]
    rig.params.set("FS_REPEAT_S", 0.0)
    rig.run(16.25, leak=True)
    assert rig.texts() == ["Failsafe: leak detected, surfacing"], "FS_REPEAT_S 0: once"


def test_an_mcu_reboot_is_accepted_said_and_time_runs_on() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD, depth_m=1.0)
    rig.run(10.0)
    before = rig.run(0.02).record.t_s
    last_tick = rig.tick - 1
    rig.tick = 0  # the MCU restarts: its tick and clock begin again
    result = rig.run(0.02)
    assert result.command.tick == 0, "the command echoes the MCU's own tick"
    assert result.record.t_s == before + 0.02
    assert rig.texts() == [f"MCU rebooted (tick {last_tick} -> 0), resumed"]
    rig.run(10.0)
    status = rig.autopilot.status()
    assert status.armed and status.mode is Mode.ALT_HOLD and status.failsafes == ()
    assert abs(status.time_s - (before + 10.02)) < 1e-6, "vehicle time ran on"


def test_a_frozen_depth_sensor_surfaces_and_clears_where_a_steady_one_never_trips() -> None:
    rig = Rig()
    rig.armed_in(Mode.ALT_HOLD, depth_m=1.0)
    rig.run(60.0)  # steady water: the reading does not move, its noise does
    assert rig.autopilot.status().failsafes == ()
    frozen = {"temperature_c": 20.0}  # the Bar30 returns one conversion again and again
    rig.run(1.9, **frozen)
    assert rig.autopilot.status().failsafes == ()
    rig.run(0.2, **frozen)
    assert rig.autopilot.status().failsafes == ("DEPTH_STUCK",)
    assert rig.autopilot.status().mode is Mode.SURFACE
    assert rig.texts() == ["Failsafe: depth sensor stuck, surfacing"]
    rig.run(0.1)
    assert rig.autopilot.status().failsafes == ()
    assert rig.texts() == ["Failsafe cleared: depth sensor stuck"]


def test_a_piston_that_does_not_follow_is_named_and_surfaces() -> None:
    rig = Rig()
    rig.params.set("FS_PSTN_TIME", 5.0)
    rig.armed_in(Mode.MANUAL, depth_m=0.5)  # MANUAL neutral: the trim, away from 50 mm
    rig.autopilot.request_mode(Mode.SURFACE)
    moving = 50.0
    for _ in range(300):  # three pistons follow at 4 mm/s, BR stays at 50 mm
        moving = min(100.0, moving + 0.08)
        rig.run(0.02, piston_mm=(moving, moving, 50.0, moving))
    assert rig.autopilot.status().failsafes == ("PISTON",)
    assert "Failsafe: piston BR not following, surfacing" in rig.texts()
    for _ in range(60):
        rig.run(0.02, piston_mm=(100.0, 100.0, 100.0, 100.0))
    assert rig.autopilot.status().failsafes == ()
    assert rig.texts() == ["Failsafe cleared: piston not following"]
