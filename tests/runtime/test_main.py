"""`reefglider-autopilot`'s command line: defaults, several --gcs, and clear refusals."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from autopilot.__main__ import parse_args
from autopilot.runtime.config import GcsTransport, SerialSpec

ENV = {"XDG_DATA_HOME": "/xdg/data", "XDG_STATE_HOME": "/xdg/state"}


def test_defaults() -> None:
    config = parse_args(["--serial", "/dev/ttyACM0"], ENV)
    assert config.serial == SerialSpec("/dev/ttyACM0", 115200)
    assert [str(url) for url in config.gcs] == ["udpout:127.0.0.1:14550"]
    assert config.data_dir == Path("/xdg/data/reefglider")
    assert config.log_dir == Path("/xdg/state/reefglider/logs")
    assert config.vehicle_file is None
    assert config.system_id == 1
    assert config.mcu_timeout_s == 0.3
    assert (config.log_max_mb, config.log_rate_kb_s) == (2000.0, 200.0)
    assert config.log_file_mb == 200.0
    assert config.realtime_priority is None


def test_log_cap_and_rate() -> None:
    config = parse_args(["--serial", "/dev/x", "--log-max-mb", "500", "--log-rate", "30"], ENV)
    assert (config.log_max_mb, config.log_rate_kb_s) == (500.0, 30.0)
    assert parse_args(["--serial", "/dev/x", "--log-max-mb", "none"], ENV).log_max_mb is None


def test_log_folder_size_defaults_to_half_a_small_cap() -> None:
    def file_mb(*argv: str) -> float:
        return parse_args(["--serial", "/dev/x", *argv], ENV).log_file_mb

    assert file_mb("--log-max-mb", "100") == 50.0
    assert file_mb("--log-file-mb", "20", "--log-max-mb", "100") == 20.0
    assert file_mb("--log-max-mb", "none") == 200.0
    assert file_mb("--log-file-mb", "none", "--log-max-mb", "none") == math.inf


def test_everything_given() -> None:
    config = parse_args(["--serial", "/dev/ttyUSB0:57600", "--gcs", "udpin:0.0.0.0:14550",
                         "--gcs", "tcpin:127.0.0.1:5760", "--vehicle", "v.toml",
                         "--data-dir", "d", "--log-dir", "l", "--sysid", "7",
                         "--mcu-timeout", "2"], ENV)
    assert config.serial == SerialSpec("/dev/ttyUSB0", 57600)
    assert [url.transport for url in config.gcs] == [GcsTransport.UDPIN, GcsTransport.TCPIN]
    assert (config.vehicle_file, config.data_dir, config.log_dir) == (
        Path("v.toml"), Path("d"), Path("l"))
    assert config.system_id == 7
    assert config.mcu_timeout_s == 2.0
    assert parse_args(["--serial", "/dev/x", "--realtime", "12"], ENV).realtime_priority == 12


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--serial", "/dev/x", "--gcs", "udp:1.2.3.4:14550"], "write udpin:HOST:PORT or udpout"),
     (["--serial", "/dev/x", "--sysid", "300"], "expected an integer in 1..254"),
     (["--serial", "/dev/x:fast"], "baud rate 'fast' is not a positive integer"),
     (["--serial", "/dev/x", "--mcu-timeout", "0.01"], "expected seconds from 0.1 to 10"),
     (["--serial", "/dev/x", "--mcu-timeout", "nan"], "expected seconds from 0.1 to 10"),
     (["--serial", "/dev/x", "--log-max-mb", "0.5"], "expected megabytes (at least 1) or 'none'"),
     (["--serial", "/dev/x", "--log-rate", "0"], "expected kB/s from 1 to 100000"),
     (["--serial", "/dev/x", "--log-file-mb", "0"], "expected megabytes (at least 1) or 'none'"),
     (["--serial", "/dev/x", "--log-file-mb", "600", "--log-max-mb", "1000"],
      "give --log-file-mb at most 500 (half the cap)"),
     (["--serial", "/dev/x", "--log-file-mb", "none"], "a long boot would outgrow the cap"),
     (["--serial", "/dev/x", "--realtime", "0"], "real-time priority 0 is outside 1..99"),
     (["--serial", "/dev/x", "--realtime", "fifo"], "'fifo' is not a whole number"),
     (["--gcs", "udpout:127.0.0.1:14550"], "the following arguments are required: --serial")],
)
def test_bad_command_lines_exit_2_with_the_reason(argv: list[str], message: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        parse_args(argv, ENV)
    assert info.value.code == 2
    assert message in capsys.readouterr().err
