"""The in-process lockstep (`reefglider-sitl --in-process`) against the pty lockstep, and the
repeatability of lockstep runs: the same seed and options give byte-identical truth files and
tick logs, for every mode and the paper's four missions."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.core.state import Mode
from autopilot.runtime.dataflash import without_clock_records
from gcs_scripts.binlog import read_binlog
from sitl.__main__ import main
from tests.sitl_runner.runner_process import ROOT, RunnerProcess

QUIET_GCS = ("--gcs", "udpin:127.0.0.1:0")
SHORT_MISSION = """version = 1
title = "test: down to 0.3 m, hold 3 s"

[[step]]
depth_m = 0.3

[[step]]
depth_m = 0.3
hold_s = 3
"""


def _files(folder: Path) -> tuple[bytes, bytes]:
    """The truth file and the (one) tick log of a run made in folder, the log without its record
    of the computer's clock."""
    (ticklog,) = sorted((folder / "logs").rglob("log.bin"))
    return (folder / "t.csv").read_bytes(), without_clock_records(ticklog.read_bytes())


def _in_process(folder: Path, capsys: pytest.CaptureFixture[str], *options: str) -> str:
    folder.mkdir()
    status = main(["--in-process", "--truth", str(folder / "t.csv"), "--log-dir",
                   str(folder / "logs"), "--data-dir", str(folder / "data"), *options])
    out = capsys.readouterr().out
    assert status == 0, out
    return out


def _pty(folder: Path, *options: str) -> str:
    folder.mkdir()
    runner = RunnerProcess("--speedup", "max", "--truth", "t.csv", "--log-dir", "logs",
                           "--data-dir", "data", *QUIET_GCS, *options, cwd=folder)
    try:
        status, out = runner.finish(timeout_s=120.0)
    finally:
        runner.kill()
    assert status == 0, out
    return out


def test_alt_hold_in_process_writes_the_pty_lockstep_files_byte_for_byte(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    options = ("--duration", "8", "--seed", "3", "--arm", "--mode", "ALT_HOLD",
               "--target-depth", "0.4")
    out = _in_process(tmp_path / "in", capsys, *options)
    _pty(tmp_path / "pty", *options)
    assert "in-process lockstep: 400 ticks in" in out
    truth, ticks = _files(tmp_path / "in")
    assert (truth, ticks) == _files(tmp_path / "pty")
    # The pty stayed open until the daemon had exited: its wait for a frame to answer with HOLD
    # ran out, and it never took the end of the run for a lost serial port (which it would log,
    # in its tick log too, had the pty closed under it).
    (daemon_log,) = (tmp_path / "pty" / "logs").rglob("daemon.log")
    said = daemon_log.read_text()
    assert "no sensor frame within 500 ms: HOLD not sent" in said
    assert "lost; reopening" not in said
    # ... and the vehicle did something that could have differed: armed, pistons moving.
    last = truth.decode().strip().splitlines()[-1].split(",")
    assert any(abs(float(mm) - 50.0) > 0.5 for mm in last[-4:])


def test_parameters_and_later_targets_are_the_same_in_process_and_through_the_daemon(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    options = ("--duration", "6", "--seed", "5", "--param", "CTRL_TYPE=0", "--param",
               "hold_dband=0.03", "--arm", "--mode", "ALT_HOLD", "--target-depth", "0.4",
               "--target-depth-at", "4:0.1")
    out = _in_process(tmp_path / "in", capsys, *options)
    pty = _pty(tmp_path / "pty", *options)
    for said in (out, pty):
        assert "parameter CTRL_TYPE = 0 set" in said and "parameter HOLD_DBAND = 0.03 set" in said
        assert "depth target 0.1 m sent at t=4.00 s" in said
    assert _files(tmp_path / "in") == _files(tmp_path / "pty")
    # A PARAM_SET: the daemon stores it in its data directory; in process nothing is written.
    stored = json.loads((tmp_path / "pty" / "data" / "params.json").read_text())["params"]
    assert stored["CTRL_TYPE"] == 0 and stored["HOLD_DBAND"] == pytest.approx(0.03)
    assert not (tmp_path / "in" / "data" / "params.json").exists()


def test_a_mission_ends_at_the_same_tick_in_process_and_through_the_daemon(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = tmp_path / "short.toml"
    mission.write_text(SHORT_MISSION, encoding="utf-8")
    options = ("--duration", "120", "--seed", "5", "--mission", str(mission))
    out = _in_process(tmp_path / "in", capsys, *options)
    pty_out = _pty(tmp_path / "pty", *options)
    assert "sitl: mission complete at t=" in out
    end = next(line for line in out.splitlines() if line.startswith("sitl: mission complete"))
    assert end in pty_out
    assert _files(tmp_path / "in") == _files(tmp_path / "pty")


def test_fixes_join_the_same_tick_in_every_pty_run_and_in_process(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The companion's AprilTag fixes (10 Hz) go out once the frame is answered, before the
    # ground station's hold: the daemon reads them before the next frame in every run.
    options = ("--duration", "4", "--seed", "7", "--arm", "--mode", "ALT_HOLD",
               "--target-depth", "0.3", "--fixes", "apriltag")
    summaries = [_pty(tmp_path / "a", *options), _pty(tmp_path / "b", *options)]
    _in_process(tmp_path / "in", capsys, *options)
    first = _files(tmp_path / "a")
    # When they differ, the runners' summaries say whether a lockstep guard or gate expired.
    assert first == _files(tmp_path / "b"), summaries
    assert first == _files(tmp_path / "in"), summaries[0]
    (ticklog,) = sorted((tmp_path / "in" / "logs").rglob("log.bin"))
    fixed = read_binlog(ticklog).column("est_fixed")
    assert fixed[-1] == 1.0  # the fixes were fused, so they could have differed


@pytest.mark.parametrize("name", ["depth_hold", "roll_sawtooth", "pitch_sawtooth", "yaw"])
def test_the_papers_missions_repeat_bit_for_bit(tmp_path: Path, name: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    # The first 16 s of each: boot, arming, the first set points or the dive before the turn.
    options = ("--duration", "16", "--seed", "11", "--mission",
               str(ROOT / "missions" / f"{name}.toml"))
    _in_process(tmp_path / "a", capsys, *options)
    _in_process(tmp_path / "b", capsys, *options)
    first = _files(tmp_path / "a")
    assert first == _files(tmp_path / "b")
    assert len(first[0].splitlines()) == 16 * 50 + 2  # header, ticks 0..800


@pytest.mark.parametrize("mode", [Mode.MANUAL, Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED,
                                  Mode.SURFACE])
def test_every_mode_repeats_bit_for_bit(tmp_path: Path, mode: Mode,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    options = ["--duration", "6", "--seed", "2", "--arm", "--mode", mode.name]
    if mode in (Mode.ALT_HOLD, Mode.GUIDED):
        options += ["--target-depth", "0.3"]
    if mode is Mode.GUIDED:
        options += ["--target-attitude=-4,6"]
    _in_process(tmp_path / "a", capsys, *options)
    _in_process(tmp_path / "b", capsys, *options)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_in_process_refuses_what_it_cannot_do(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, complaint in (
            (["--in-process", "--speedup", "10"], "lockstep only"),
            (["--in-process", "--gcs", "udpout:127.0.0.1:14550"], "opens no socket"),
            (["--in-process", "--open-loop", "50,50,50,50"], "no --no-autopilot or --open-loop"),
            (["--in-process", "--mcu", "firmware"], "--mcu firmware needs the pty lockstep"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        assert complaint in capsys.readouterr().err
