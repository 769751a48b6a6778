"""The simulated MCU: sensor frames, faults, battery, determinism and the truth CSV."""

from __future__ import annotations

import io
import math

import numpy as np

from autopilot.link_contract import CommandFlags, McuStatus
from autopilot.model.hydrostatics import GRAVITY_M_S2
from sitl.plant import PlantConfig
from sitl.sensors import PRESSURE_OFFSET_SIGMA_PA, SensorFaults, pressure_noise_pa
from sitl.simulated_mcu import SimulatedMcu
from sitl.truth import TRUTH_COLUMNS, TruthWriter
from tests.sim.plant_cases import MODEL, RHO, TRIM_MM

SIXTEENTH_DEG = math.radians(1.0 / 16.0)


def _euler(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _closed_loop(seed: int, ticks: int) -> tuple[str, list[object]]:
    """A crude depth loop on the measured pressure, so sensor noise reaches the truth."""
    mcu = SimulatedMcu(MODEL, PlantConfig(), seed=seed, start_depth_m=1.0, pistons_mm=TRIM_MM)
    stream = io.StringIO()
    truth = TruthWriter(stream)
    frames: list[object] = []
    surface_pa = 101325.0
    for _ in range(ticks):
        frame = mcu.sensor_frame()
        frames.append(frame)
        truth.write(mcu.state)
        depth_m = (frame.pressure_pa - surface_pa) / (RHO * GRAVITY_M_S2)
        correction_mm = 300.0 * (depth_m - 1.2)
        mcu.apply([t + correction_mm for t in TRIM_MM], CommandFlags.ARMED)
        mcu.advance()
    return stream.getvalue(), frames


def test_same_seed_same_run_bit_for_bit_and_another_seed_differs() -> None:
    first, frames_1 = _closed_loop(7, 400)
    second, frames_2 = _closed_loop(7, 400)
    other, frames_3 = _closed_loop(8, 400)
    assert first == second
    assert frames_1 == frames_2
    assert first != other
    assert frames_1 != frames_3


def test_truth_csv_has_exactly_the_issue_columns() -> None:
    text, _ = _closed_loop(1, 10)
    lines = text.splitlines()
    assert lines[0] == (
        "t_s,north_m,east_m,depth_m,roll_deg,pitch_deg,yaw_deg,u_mps,v_mps,w_mps,"
        "p_dps,q_dps,r_dps,piston_fl_mm,piston_bl_mm,piston_br_mm,piston_fr_mm"
    )
    assert tuple(lines[0].split(",")) == TRUTH_COLUMNS
    assert len(lines) == 11
    row = [float(cell) for cell in lines[2].split(",")]
    assert len(row) == len(TRUTH_COLUMNS)
    np.testing.assert_allclose(row[0], 0.02)
    np.testing.assert_allclose(row[3], 1.0, atol=1e-3)
    np.testing.assert_allclose(row[13:], TRIM_MM, atol=0.5)


def test_sensor_frame_numbers() -> None:
    mcu = SimulatedMcu(MODEL, PlantConfig(), seed=3, start_depth_m=2.0, pistons_mm=TRIM_MM,
                       attitude_deg=(4.0, -3.0, 40.0))
    pressures = []
    for _ in range(400):
        mcu.apply(TRIM_MM, CommandFlags.HOLD)
        mcu.advance()
        frame = mcu.sensor_frame()
        pressures.append(frame.pressure_pa)
        roll, pitch, yaw = _euler(frame.quat_wxyz)
        for angle in (roll, pitch):
            assert abs(angle / SIXTEENTH_DEG - round(angle / SIXTEENTH_DEG)) < 1e-6
        for rate in frame.rate_body_rad_s:
            assert abs(rate / SIXTEENTH_DEG - round(rate / SIXTEENTH_DEG)) < 1e-6
        assert abs(frame.pressure_pa / 20.0 - round(frame.pressure_pa / 20.0)) < 1e-6
    state = mcu.state
    assert frame.tick == 400 and frame.mcu_time_us == 8_000_000
    assert frame.status == McuStatus.NONE and not frame.leak
    assert (frame.imu_calib.system, frame.imu_calib.gyro, frame.imu_calib.mag) == (3, 3, 0)
    assert abs(math.degrees(roll - state.eta[3])) < 1.5  # bias 0.3 deg sigma, noise 0.05
    assert abs(math.degrees(pitch - state.eta[4])) < 1.5
    # IMU mode: heading relative to the heading at power-up (40 deg), drifting with the gyro bias
    relative = math.remainder(yaw - (state.eta[5] - math.radians(40.0)), 2 * math.pi)
    assert abs(math.degrees(relative)) < 3.0
    expected_pa = 101325.0 + RHO * GRAVITY_M_S2 * state.depth_m
    np.testing.assert_allclose(np.mean(pressures), expected_pa, atol=5 * PRESSURE_OFFSET_SIGMA_PA)
    np.testing.assert_allclose(np.std(pressures), pressure_noise_pa(MODEL.sensors), rtol=0.25)
    np.testing.assert_allclose(frame.piston_mm, [p.motor_mm for p in state.pistons], atol=0.3)
    assert 11.0 < frame.battery_v < 12.6


def test_pressure_noise_follows_the_oversampling() -> None:
    np.testing.assert_allclose(pressure_noise_pa(MODEL.sensors), 40.0)  # OSR 2048: 0.4 mbar


def test_faults_blank_the_sensor_and_set_the_status_bit() -> None:
    mcu = SimulatedMcu(MODEL, PlantConfig(), seed=1, start_depth_m=1.0, pistons_mm=TRIM_MM)
    mcu.set_faults(SensorFaults(imu_dead=True, pressure_dead=True, leak=True))
    mcu.advance()
    frame = mcu.sensor_frame()
    assert frame.status == McuStatus.IMU_FAULT | McuStatus.BARO_FAULT
    assert all(math.isnan(v) for v in (*frame.quat_wxyz, *frame.rate_body_rad_s))
    assert math.isnan(frame.pressure_pa) and math.isnan(frame.temperature_c)
    assert frame.leak
    mcu.set_faults(SensorFaults())
    mcu.advance()
    frame = mcu.sensor_frame()
    assert frame.status == McuStatus.NONE and math.isfinite(frame.pressure_pa)


def test_battery_sags_while_the_pistons_run() -> None:
    mcu = SimulatedMcu(MODEL, PlantConfig(), seed=2, start_depth_m=1.0, pistons_mm=TRIM_MM)
    volts_still = []
    for _ in range(50):
        mcu.advance()
        volts_still.append(mcu.sensor_frame().battery_v)
    volts_moving = []
    mcu.apply((0.0, 0.0, 0.0, 0.0), CommandFlags.ARMED)
    for _ in range(50):
        mcu.advance()
        volts_moving.append(mcu.sensor_frame().battery_v)
    sag_v = np.mean(volts_still) - np.mean(volts_moving[5:])
    # Four motors at 0.2 A (retracting: no-load current) through 0.06 ohm: 48 mV.
    np.testing.assert_allclose(sag_v, 4 * 0.2 * 0.06, atol=0.01)
    assert mcu.state.pistons[0].energy_j > 0.0


def test_hold_flag_stops_and_no_command_holds_still() -> None:
    mcu = SimulatedMcu(MODEL, PlantConfig(), seed=2, start_depth_m=1.0, pistons_mm=TRIM_MM)
    for _ in range(25):
        mcu.advance()
    assert mcu.state.piston_positions_mm == TRIM_MM
    mcu.apply((100.0, 100.0, 100.0, 100.0), CommandFlags.ARMED | CommandFlags.HOLD)
    mcu.advance()
    assert mcu.state.piston_positions_mm == TRIM_MM
    mcu.apply((100.0, 100.0, 100.0, 100.0), CommandFlags.ARMED)
    mcu.advance()
    assert all(p > t for p, t in zip(mcu.state.piston_positions_mm, TRIM_MM, strict=True))
    assert mcu.tick == 27


def test_stall_detector_trips_when_the_load_beats_the_motor() -> None:
    deep = SimulatedMcu(MODEL, PlantConfig(floor_depth_m=None), seed=4, start_depth_m=25.0,
                        pistons_mm=TRIM_MM)  # 627 N on each piston, above the 522 N stall
    shallow = SimulatedMcu(MODEL, PlantConfig(), seed=4, start_depth_m=1.0, pistons_mm=TRIM_MM)
    start_motor_mm = deep.state.pistons[0].motor_mm
    for mcu in (deep, shallow):
        mcu.apply([t + 10.0 for t in TRIM_MM], CommandFlags.ARMED)
    ticks_to_trip = None
    for tick in range(1, 100):
        deep.advance()
        shallow.advance()
        assert not shallow.sensor_frame().status & McuStatus.PISTON_STALL
        if ticks_to_trip is None and deep.sensor_frame().status & McuStatus.PISTON_STALL:
            ticks_to_trip = tick
    assert ticks_to_trip is not None
    np.testing.assert_allclose(ticks_to_trip * SimulatedMcu.TICK_S, SimulatedMcu.STALL_S,
                               atol=0.021)
    assert deep.state.pistons[0].motor_mm == start_motor_mm  # never moved
    assert deep.state.pistons[0].energy_j > 0.0  # but drew stall current
