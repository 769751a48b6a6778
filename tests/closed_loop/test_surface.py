"""SURFACE brings the vehicle up from 2 m with the IMU and the pressure sensor dead."""

from __future__ import annotations

import numpy as np

from autopilot.core.state import Mode
from sitl.sensors import SensorFaults
from tests.closed_loop.harness import Loop

DEAD = SensorFaults(imu_dead=True, pressure_dead=True)
NEUTRAL_MM = (81.4, 81.4, 81.4, 81.4)  # the 5 % heavy plant's neutral stroke


def _floating_depth_m(loop: Loop) -> float:
    return loop.mcu.plant.initial_state(None, (100.0, 100.0, 100.0, 100.0)).depth_m


def _assert_surfaces(loop: Loop, within_s: float) -> None:
    start = loop.mcu.state.t_s
    loop.run(within_s)
    rows = loop.segment(start + within_s - 5.0, np.inf)
    floating = _floating_depth_m(loop) - loop.boot_depth_m
    # at the surface and staying there (still bobbing a few cm after the ascent)
    assert np.all(rows[:, 1] < floating + 0.10)
    assert abs(float(np.mean(rows[:, 1])) - floating) < 0.05
    assert loop.records[-1].cmd_fl_mm == 100.0 and loop.records[-1].mode == Mode.SURFACE


def test_failsafes_surface_when_both_sensors_die() -> None:
    loop = Loop(start_depth_m=2.0, pistons_mm=NEUTRAL_MM)
    loop.run(5.0)
    loop.arm(Mode.ALT_HOLD)
    loop.run(5.0)
    loop.mcu.set_faults(DEAD)
    _assert_surfaces(loop, within_s=35.0)
    texts = [m.text for m in loop.autopilot.drain_messages()]
    # each failsafe's message, then its repeats (every FS_REPEAT_S while it acts)
    assert list(dict.fromkeys(texts)) == ["Armed", "Failsafe: depth sensor bad, surfacing",
                                          "Failsafe: IMU stale, surfacing"]


def test_operator_surface_with_every_sensor_dead_and_failsafes_off() -> None:
    loop = Loop(start_depth_m=2.0, pistons_mm=NEUTRAL_MM,
                params={"FS_DEPTH_ENABLE": 0, "FS_IMU_ENABLE": 0})
    loop.run(5.0)
    loop.arm(Mode.MANUAL)
    assert loop.autopilot.manual_control(0.0, 0.0, 0.5, 0.0) is None
    loop.mcu.set_faults(DEAD)
    loop.run(2.0)
    assert not loop.autopilot.request_mode(Mode.ALT_HOLD).accepted
    assert loop.autopilot.request_mode(Mode.SURFACE).accepted
    _assert_surfaces(loop, within_s=35.0)
