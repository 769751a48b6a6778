"""deploy/: the udev rule and the systemd unit say what docs/vehicle-setup.md says."""

from __future__ import annotations

import configparser
import re
from pathlib import Path

from autopilot.runtime.teensy_port import TEENSY_SERIAL_PID, TEENSY_VID

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def test_the_udev_rule_matches_the_teensy_that_serial_auto_looks_for() -> None:
    rule = next(line for line in (DEPLOY / "99-reefglider-mcu.rules").read_text().splitlines()
                if line and not line.startswith("#"))
    assert f'ATTRS{{idVendor}}=="{TEENSY_VID:04x}"' in rule
    assert f'ATTRS{{idProduct}}=="{TEENSY_SERIAL_PID:04x}"' in rule
    assert 'SYMLINK+="reefglider-mcu"' in rule
    assert 'ENV{ID_MM_DEVICE_IGNORE}="1"' in rule


def test_the_unit_restarts_on_failure_and_logs_to_the_journal_and_the_log_dir() -> None:
    unit = configparser.ConfigParser(interpolation=None, strict=False)
    unit.optionxform = str  # type: ignore[assignment,method-assign]
    unit.read(DEPLOY / "reefglider-autopilot.service")
    service = unit["Service"]
    assert service["Restart"] == "on-failure"
    assert service["StandardOutput"] == service["StandardError"] == "journal"
    assert service["LogsDirectory"] == "reefglider"
    assert re.search(r"--serial /dev/reefglider-mcu .*--log-dir /var/log/reefglider",
                     service["ExecStart"])
    realtime = re.search(r"--realtime (\d+)", service["ExecStart"])
    assert realtime is not None and int(service["LimitRTPRIO"]) >= int(realtime.group(1))
    assert unit["Install"]["WantedBy"] == "multi-user.target"
