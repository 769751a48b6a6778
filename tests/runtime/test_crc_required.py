"""The daemon never runs with pymavlink's MAV_IGNORE_CRC set (its dialects would then accept
frames whose checksum fails, on the MCU link and every ground-station link)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega

from autopilot.errors import LocalLinkError
from autopilot.protocol.dialect import reefglider_mcu
from autopilot.protocol.mavlink_codec import MavlinkCodec, require_crc_check

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("value", ["1", "0"])  # pymavlink takes any non-empty value, "0" too
def test_daemon_refuses_to_start_with_mav_ignore_crc(tmp_path: Path, value: str) -> None:
    env = {**os.environ, "MAV_IGNORE_CRC": value, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "autopilot", "--serial", str(tmp_path / "none"),
         "--data-dir", str(tmp_path / "data"), "--log-dir", str(tmp_path / "logs"),
         "--gcs", "udpin:127.0.0.1:0"],
        env=env, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 1
    assert "MAV_IGNORE_CRC is set in the environment" in done.stderr
    assert not (tmp_path / "logs").exists()  # refused before the first boot


def test_check_names_the_lax_dialects(monkeypatch: pytest.MonkeyPatch) -> None:
    require_crc_check(ardupilotmega, reefglider_mcu)
    monkeypatch.setattr(reefglider_mcu, "MAVLINK_IGNORE_CRC", "1")
    with pytest.raises(LocalLinkError, match="reefglider_mcu"):
        require_crc_check(ardupilotmega, reefglider_mcu)
    with pytest.raises(LocalLinkError, match="MAV_IGNORE_CRC"):
        MavlinkCodec(reefglider_mcu, system_id=1, component_id=1)
