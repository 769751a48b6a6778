"""The hardware checks: MCU reboots, stuck sensors told from steady ones, pistons that do not
follow, and the failsafe message repeats."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.core.failsafe_repeat import RepeatPolicy
from autopilot.core.hardware_checks import (
    FollowConfig,
    McuClock,
    PistonFollowDetector,
    StuckDetector,
    imu_channels,
    pressure_channels,
)
from autopilot.link_contract import (
    CommandFlags,
    ImuCalibration,
    McuStatus,
    PistonCommand,
    SensorFrame,
)
from autopilot.model.vehicle import load_vehicle
from sitl.plant import PlantConfig
from sitl.simulated_mcu import SimulatedMcu

TICK_S = 0.02


def _frame(tick: int, time_us: int | None = None, pressure_pa: float = 110_000.0,
           temperature_c: float = 20.0, piston_mm: tuple[float, float, float, float] = (
               50.0, 50.0, 50.0, 50.0), status: McuStatus = McuStatus.NONE) -> SensorFrame:
    return SensorFrame(
        tick=tick, mcu_time_us=tick * 20_000 if time_us is None else time_us,
        quat_wxyz=(1.0, 0.0, 0.0, 0.0), rate_body_rad_s=(0.0, 0.0, 0.0),
        imu_calib=ImuCalibration(3, 3, 3, 0), pressure_pa=pressure_pa,
        temperature_c=temperature_c, piston_mm=piston_mm, battery_v=12.0, leak=False,
        status=status)


# ----------------------------------------------------------------- MCU reboot


def test_vehicle_time_runs_on_across_an_mcu_reboot_and_the_reboot_is_reported_once() -> None:
    clock = McuClock()
    times = []
    reboots = []
    for tick in [*range(3000), *range(100)]:
        frame, reboot = clock.rebase(_frame(tick))
        times.append(frame.mcu_time_us)
        assert frame.tick == tick, "the tick is echoed as the MCU sent it"
        if reboot is not None:
            reboots.append(reboot)
    assert np.all(np.diff(times) == 20_000), "one tick apart throughout, across the reboot"
    assert len(reboots) == 1 and clock.reboots == 1
    assert (reboots[0].last_tick, reboots[0].tick) == (2999, 0)
    assert reboots[0].vehicle_time_s == pytest.approx(60.0)
    assert reboots[0].describe() == "MCU rebooted (tick 2999 -> 0), resumed"


def test_a_reboot_seen_only_in_the_mcu_time_counts_too() -> None:
    clock = McuClock()
    clock.rebase(_frame(10, time_us=5_000_000))
    frame, reboot = clock.rebase(_frame(11, time_us=0))
    assert reboot is not None and frame.mcu_time_us == 5_020_000


# ----------------------------------------------------------------- stuck or steady


def _live_frames(seconds: float, seed: int = 5) -> list[SensorFrame]:
    """A real sensor suite's frames, the vehicle floating still (steady water)."""
    mcu = SimulatedMcu(load_vehicle(), PlantConfig(), seed=seed, start_depth_m=2.0,
                       pistons_mm=(50.0, 50.0, 50.0, 50.0))
    frames = []
    for _ in range(round(seconds / TICK_S)):
        frames.append(mcu.sensor_frame())
        mcu.apply((50.0, 50.0, 50.0, 50.0), CommandFlags.HOLD)
        mcu.advance()
    return frames


def test_steady_water_is_never_stuck_where_a_value_change_timeout_trips() -> None:
    """ArduSub #30854: "no change for 2 s" calls a steady sensor dead. Over 10 minutes at a
    held depth the Bar30 reading sits still, yet its noise
    keeps the stuck check quiet."""
    frames = _live_frames(120.0)
    depth = StuckDetector("depth sensor")
    imu = StuckDetector("IMU")
    longest_repeat = 0
    run = 0
    for previous, frame in zip(frames, frames[1:], strict=False):
        t_s = frame.mcu_time_us * 1e-6
        assert not depth.update(t_s, frame.tick, pressure_channels(frame), 2.0)
        assert not imu.update(t_s, frame.tick, imu_channels(frame), 2.0)
        run = run + 1 if frame.pressure_pa == previous.pressure_pa else 0
        longest_repeat = max(longest_repeat, run)
    pressures = np.array([f.pressure_pa for f in frames])
    assert np.ptp(pressures[-1500:]) < 400.0, "still water: the reading is steady"
    assert longest_repeat >= 2, "the pressure alone does repeat"


def test_a_frozen_bar30_is_stuck_after_stuck_s_and_clears_on_the_first_new_sample() -> None:
    depth = StuckDetector("depth sensor")
    frozen = _frame(0)
    stuck_at = None
    for tick in range(1, 200):
        if depth.update(tick * TICK_S, tick, pressure_channels(replace(frozen, tick=tick)), 2.0):
            stuck_at = stuck_at or tick
    assert stuck_at == 101, "the sample of tick 1 repeated for 2 s, counted on the MCU ticks"
    assert depth.frozen_s(199 * TICK_S) == pytest.approx(3.96)
    assert not depth.update(200 * TICK_S, 200, (110_020.0, 20.0), 2.0)


def test_repeated_frames_of_one_tick_and_invalid_samples_do_not_count() -> None:
    depth = StuckDetector("depth sensor")
    for _ in range(500):  # one MCU sample delivered again and again: no new evidence
        assert not depth.update(1.0, 7, (1.0, 2.0), 2.0)
    bad = _frame(8, pressure_pa=math.nan, status=McuStatus.BARO_FAULT)
    assert pressure_channels(bad) is None
    assert not depth.update(1.0, 8, None, 2.0)
    assert not depth.update(1.0, 9, (1.0, 2.0), 0.0), "stuck_s 0 turns it off"


# ----------------------------------------------------------------- pistons


def _command(target_mm: float, flags: CommandFlags = CommandFlags.ARMED) -> PistonCommand:
    return PistonCommand(0, (target_mm, target_mm, target_mm, target_mm), flags)


def test_a_jammed_piston_is_named_within_the_window_and_free_ones_are_not() -> None:
    detector = PistonFollowDetector()
    config = FollowConfig()
    stuck_at = None
    for tick in range(400):
        t_s = tick * TICK_S
        moving = min(80.0, 50.0 + 2.5 * t_s)  # three pistons follow at a loaded 2.5 mm/s
        frame = _frame(tick, piston_mm=(moving, 50.0, moving, moving))
        if detector.update(t_s, frame, _command(80.0), config) and stuck_at is None:
            stuck_at = t_s
    assert detector.stuck() == (1,) and detector.names() == "BL"
    assert stuck_at == pytest.approx(5.0)


def test_a_piston_that_moves_again_clears_and_hold_or_watchdog_is_not_judged() -> None:
    detector = PistonFollowDetector()
    config = FollowConfig()
    for tick in range(300):
        detector.update(tick * TICK_S, _frame(tick), _command(90.0), config)
    assert detector.stuck() == (0, 1, 2, 3)
    detector.update(6.02, _frame(301, piston_mm=(51.5, 51.5, 51.5, 51.5)), _command(90.0), config)
    assert detector.stuck() == ()
    quiet = PistonFollowDetector()
    for tick in range(500):
        t_s = tick * TICK_S
        quiet.update(t_s, _frame(tick), _command(90.0, CommandFlags.HOLD), config)
        quiet.update(t_s, _frame(tick, status=McuStatus.WATCHDOG_SURFACING), _command(90.0),
                     config)
        quiet.update(t_s, _frame(tick, piston_mm=(math.nan,) * 4), _command(90.0), config)
    assert quiet.stuck() == ()


def test_a_piston_jammed_close_to_a_hold_s_wandering_target_is_named() -> None:
    # A depth hold moves the targets by about a millimetre (CTRL_TYPE 2): jammed 2 mm above
    # where the others rest, BL's error wanders between 1.2 and 2.8 mm, never into its band.
    detector = PistonFollowDetector()
    for tick in range(300):
        t_s = tick * TICK_S
        target = 80.5 + 0.8 * math.sin(1.3 * t_s)
        frame = _frame(tick, piston_mm=(target, 82.5, target, target))
        command = PistonCommand(0, (target, target, target, target), CommandFlags.ARMED)
        detector.update(t_s, frame, command, FollowConfig())
    assert detector.stuck() == (1,)


def test_a_target_that_keeps_moving_does_not_hide_a_piston_that_does_not() -> None:
    detector = PistonFollowDetector()
    for tick in range(300):
        t_s = tick * TICK_S
        detector.update(t_s, _frame(tick), _command(55.0 + 8.0 * t_s), FollowConfig())
    assert detector.stuck() == (0, 1, 2, 3)


# ----------------------------------------------------------------- repeats


def test_active_failsafe_messages_repeat_each_period_until_cleared() -> None:
    policy: RepeatPolicy[str] = RepeatPolicy()
    policy.sent("LEAK", 10.0)
    assert policy.due(29.9, 20.0) == []
    assert policy.next_due_s(20.0) == 30.0
    assert policy.due(30.0, 20.0) == ["LEAK"]
    assert policy.due(40.0, 20.0) == []
    policy.cleared("LEAK")
    assert policy.due(100.0, 20.0) == [] and policy.next_due_s(20.0) is None
    policy.sent("GCS", 0.0)
    assert policy.due(1000.0, 0.0) == [], "period 0: no repeats"
