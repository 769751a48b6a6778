"""`reefglider-sitl`'s command line: each option becomes the config value it names."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from autopilot.core.state import Mode
from sitl.__main__ import build_parser, config_from_args
from sitl.environment import parse_water_density
from sitl.runner import DEFAULT_GCS_URL, DaemonChoice, RunnerConfig, daemon_argv
from tests.sitl_runner.runner_process import ROOT


def _config(*argv: str) -> RunnerConfig:
    return config_from_args(build_parser().parse_args(list(argv)))


def test_defaults_are_make_sims_first_run() -> None:
    config = _config()
    assert config.speedup == 1.0
    assert config.duration_s is None
    assert config.start_depth_m is None  # floating at the surface
    assert config.daemon is DaemonChoice.SPAWN
    assert config.gcs_urls == (DEFAULT_GCS_URL,)
    assert config.data_dir == Path("sitl-data")
    assert config.log_dir == Path("logs")
    assert config.water_density_kg_m3 == 997.0
    assert not config.actions.any
    assert not config.faults.any


def test_every_option_lands_in_the_config() -> None:
    config = _config(
        "--speedup", "max", "--seed", "9", "--duration", "12.5", "--water", "salt",
        "--start-depth", "2", "--truth", "t.csv", "--link-garbage", "40", "--link-drop", "0.1",
        "--link-latency", "30", "--gcs", "udpin:0.0.0.0:14550", "--gcs", "tcpin:0.0.0.0:5760",
        "--data-dir", "d", "--log-dir", "l", "--sysid", "7", "--arm", "--mode", "alt_hold",
        "--target-depth", "0.5", "--target-attitude=-3,12", "--param", "ctrl_type=0",
        "--param", "HOLD_DBAND=0.03", "--target-depth-at", "40:0.58", "--target-depth-at",
        "20:0.3")
    assert config.speedup is None
    assert config.seed == 9
    assert config.duration_ticks == 625
    assert config.water_density_kg_m3 == 1025.0
    assert config.start_depth_m == 2.0
    assert config.truth_file == Path("t.csv")
    assert (config.faults.garbage_bytes_per_s, config.faults.drop_probability,
            config.faults.latency_ticks) == (40.0, 0.1, 2)
    assert config.gcs_urls == ("udpin:0.0.0.0:14550", "tcpin:0.0.0.0:5760")
    assert config.system_id == 7
    assert config.actions.arm
    assert config.actions.mode is Mode.ALT_HOLD
    assert config.actions.target_depth_m == 0.5
    assert config.actions.target_attitude_deg == (-3.0, 12.0)
    assert config.actions.params == (("CTRL_TYPE", 0), ("HOLD_DBAND", 0.03))
    assert config.actions.depth_targets_at == ((40.0, 0.58), (20.0, 0.3))


def test_open_loop_and_water_density_number() -> None:
    config = _config("--open-loop", "80,50,50,80", "--water", "1010")
    assert config.daemon is DaemonChoice.OPEN_LOOP
    assert config.open_loop_mm == (80.0, 50.0, 50.0, 80.0)
    assert config.water_density_kg_m3 == 1010.0
    assert _config("--no-autopilot").daemon is DaemonChoice.BY_HAND


@pytest.mark.parametrize("argv", [
    ["--speedup", "0"], ["--speedup", "fast"], ["--open-loop", "50,50,50"],
    ["--open-loop", "50,50,50,120"], ["--no-autopilot", "--open-loop", "50,50,50,50"],
    ["--water", "brackish"], ["--water", "2000"], ["--link-drop", "2"], ["--mode", "LOITER"],
    ["--target-attitude", "5"], ["--sysid", "0"], ["--duration", "-1"],
    ["--log-file-mb", "0.5"], ["--log-max-mb", "lots"], ["--realtime", "0"],
    ["--realtime", "100"], ["--realtime", "high"], ["--target-depth-at", "40"],
    ["--target-depth-at", "-1:0.5"],
])
def test_bad_values_exit_2_with_a_message(argv: list[str],
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        _config(*argv)
    assert exit_info.value.code == 2
    assert "error:" in capsys.readouterr().err


@pytest.mark.parametrize(("param", "message"), [
    ("CTRL_TYPE=3", "argument --param: CTRL_TYPE: 3 outside 0..2"),
    ("CTRL_TYPE=1.5", "argument --param: CTRL_TYPE: 1.5 is not an integer"),
    ("HOLD_DBAND=0.5", "argument --param: HOLD_DBAND: 0.5 outside 0..0.2 m"),
    ("CTRL_TYP=1", "no parameter 'CTRL_TYP' (did you mean CTRL_TYPE?)"),
    ("CTRL_TYPE", "give NAME=VALUE"),
    ("CTRL_TYPE=two", "'two' is not a number"),
])
def test_a_parameter_is_checked_before_anything_starts(
        param: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        _config("--param", param)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_later_depth_targets_are_a_mode_s_not_a_mission_s() -> None:
    with pytest.raises(ValueError, match="--target-depth-at is for a mode's depth targets"):
        _config("--mission", str(ROOT / "missions" / "depth_hold.toml"), "--target-depth-at",
                "40:0.58")


def test_open_loop_with_link_faults_is_refused() -> None:
    with pytest.raises(ValueError, match="open-loop"):
        _config("--open-loop", "50,50,50,50", "--link-drop", "0.5")


def test_daemon_command_line_passes_gcs_dirs_vehicle_and_sysid() -> None:
    config = _config("--gcs", "udpin:0.0.0.0:14550", "--data-dir", "d", "--log-dir", "l",
                     "--vehicle", "v.toml", "--sysid", "3")
    argv = daemon_argv(config, "/dev/pts/9", ["udpout:127.0.0.1:40000"])
    assert argv[:3] == [sys.executable, "-m", "autopilot"]
    assert argv[3:] == ["--serial", "/dev/pts/9", "--gcs", "udpin:0.0.0.0:14550",
                        "--gcs", "udpout:127.0.0.1:40000", "--data-dir", "d", "--log-dir", "l",
                        "--sysid", "3", "--mcu-timeout", "2", "--vehicle", "v.toml"]


def test_log_folder_options_are_the_daemons() -> None:
    config = _config("--log-file-mb", "20", "--log-max-mb", "100")
    assert daemon_argv(config, "/dev/pts/9")[-4:] == ["--log-file-mb", "20", "--log-max-mb", "100"]
    assert "--log-file-mb" not in daemon_argv(_config(), "/dev/pts/9")
    with pytest.raises(ValueError, match="starts no daemon"):
        _config("--in-process", "--log-file-mb", "20")


def test_realtime_is_the_daemons() -> None:
    assert daemon_argv(_config("--realtime", "12"), "/dev/pts/9")[-2:] == ["--realtime", "12"]
    assert "--realtime" not in daemon_argv(_config(), "/dev/pts/9")
    with pytest.raises(ValueError, match="starts no daemon"):
        _config("--in-process", "--realtime", "12")


def test_water_is_parsed_by_the_environment_module(capsys: pytest.CaptureFixture[str]) -> None:
    assert _config("--water", "Salt").water_density_kg_m3 == parse_water_density("salt")
    with pytest.raises(SystemExit):
        _config("--water", "brackish")
    assert "water must be 'fresh', 'salt' or a density in kg/m^3" in capsys.readouterr().err
