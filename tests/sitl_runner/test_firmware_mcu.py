"""`reefglider-sitl --mcu firmware`: the real firmware core as the MCU, the daemon unchanged."""

from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from sitl.__main__ import main
from sitl.firmware_mcu import REPORT, TICK_REQUEST, find_or_build_binary
from sitl.truth import TRUTH_COLUMNS
from tests.sitl_runner.runner_process import RunnerProcess

QUIET_GCS = ("--gcs", "udpin:127.0.0.1:0")
FIRMWARE_DIR = Path(__file__).resolve().parents[2] / "firmware"


def test_the_plant_protocol_records_have_the_firmwares_sizes() -> None:
    header = (FIRMWARE_DIR / "host" / "plant_protocol.hpp").read_text(encoding="utf-8")
    assert f"sizeof(TickRequest) == {TICK_REQUEST.size}" in header
    assert f"sizeof(Report) == {REPORT.size}" in header


def test_alt_hold_with_the_firmware_settles_and_holds_within_3_cm(tmp_path: Path) -> None:
    find_or_build_binary()  # built before the run's wall-clock start-up limits
    # Settled 20 s after arming (docs/sitl.md); 15 s of holding are checked, as the 300 s
    # done-when run holds (2.7 cm at worst from 30 s to 300 s, measured).
    runner = RunnerProcess("--mcu", "firmware", "--speedup", "max", "--duration", "45",
                           "--arm", "--mode", "ALT_HOLD", "--target-depth", "0.5",
                           "--truth", "t.csv", *QUIET_GCS, cwd=tmp_path)
    try:
        status, out = runner.finish(timeout_s=400.0)
    finally:
        runner.kill()
    assert status == 0, out
    assert "MCU: the host firmware" in out
    assert "watchdog trips 0" in out
    rows = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    depth = rows[:, TRUTH_COLUMNS.index("depth_m")]
    below_start = depth - depth[0]  # the autopilot's zero is the depth at boot
    settled = below_start[rows[:, 0] >= 30.0]
    assert np.max(np.abs(settled - 0.5)) < 0.03, (settled.min(), settled.max())


def test_a_killed_daemon_leaves_the_firmwares_watchdog_to_surface_the_vehicle(
        tmp_path: Path) -> None:
    find_or_build_binary()
    runner = RunnerProcess("--mcu", "firmware", "--speedup", "max", "--duration", "40",
                           "--arm", "--mode", "ALT_HOLD", "--target-depth", "0.5",
                           "--truth", "t.csv", *QUIET_GCS, cwd=tmp_path)
    try:
        pid = int(runner.read_until(r"autopilot daemon started: pid (\d+)").group(1))
        runner.read_until(r"armed at t=", timeout_s=120.0)
        os.kill(pid, signal.SIGKILL)
        died_s = float(runner.read_until(
            r"the autopilot daemon exited by itself with status -9 at t=([\d.]+) s").group(1))
        status, out = runner.finish(timeout_s=300.0)
    finally:
        runner.kill()
    assert status == 1
    assert "sitl: failed at t=40.00 s (2000 ticks)" in out
    # Once a second the runner's ground station waits for the daemon's TIMESYNC answer; a dead
    # daemon gives none, and the plant runs on without holding its frames for it.
    held = re.search(r"(\d+) ground-station exchanges held a frame", out)
    assert held is not None, out
    assert int(held[1]) <= int(died_s), (held[0], died_s)
    assert "sitl: FAILED: the autopilot daemon exited by itself with status -9" in out
    rows = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    assert rows[-1, 0] == 40.0  # the truth runs to the end of --duration
    pistons = rows[-1, TRUTH_COLUMNS.index("piston_fl_mm"):]
    assert np.all(pistons > 99.0)  # every piston out: the firmware's watchdog
    depth = rows[:, TRUTH_COLUMNS.index("depth_m")]
    assert depth[-1] <= depth[0] + 0.01  # back at the surface


def test_open_loop_through_the_firmware_holds_the_targets_by_its_pwm(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    find_or_build_binary()
    truth = tmp_path / "t.csv"
    status = main(["--mcu", "firmware", "--open-loop", "70,50,50,70", "--duration", "20",
                   "--speedup", "max", "--truth", str(truth)])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "MCU: the host firmware" in out
    rows = np.loadtxt(truth, delimiter=",", skiprows=1)
    assert rows.shape == (1001, len(TRUTH_COLUMNS))
    pistons = rows[-1, TRUTH_COLUMNS.index("piston_fl_mm"):]
    np.testing.assert_allclose(pistons, [70.0, 50.0, 50.0, 70.0], atol=0.5)
    pitch = rows[:, TRUTH_COLUMNS.index("pitch_deg")]
    assert pitch[-1] > 1.0  # the front pair out: nose up, as with the emulator's open loop
