"""`--serial auto`: the one Teensy by USB id, or a clear refusal."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from serial.tools import list_ports_common

from autopilot.__main__ import parse_args
from autopilot.runtime import teensy_port
from autopilot.runtime.teensy_port import PortNotFound, find_teensy


@dataclass
class Port:
    device: str
    vid: int | None
    pid: int | None
    serial_number: str | None = None


def test_the_one_teensy_is_found_among_other_ports() -> None:
    ports = [Port("/dev/ttyS0", None, None), Port("/dev/ttyUSB0", 0x0403, 0x6001),
             Port("/dev/ttyACM1", 0x16C0, 0x0483, "12345")]
    assert find_teensy(ports) == "/dev/ttyACM1"


def test_no_teensy_names_the_ports_seen() -> None:
    with pytest.raises(PortNotFound, match=r"no Teensy .*seen: /dev/ttyS0, /dev/ttyUSB0"):
        find_teensy([Port("/dev/ttyS0", None, None), Port("/dev/ttyUSB0", 0x0403, 0x6001)])
    with pytest.raises(PortNotFound, match=r"seen: none"):
        find_teensy([])


def test_a_teensy_in_bootloader_or_another_mode_is_not_taken() -> None:
    # 16c0:0478 is the HalfKay bootloader, 16c0:0486 a raw-HID sketch: no serial link there.
    with pytest.raises(PortNotFound):
        find_teensy([Port("/dev/hidraw0", 0x16C0, 0x0478), Port("/dev/ttyACM0", 0x16C0, 0x0486)])


def test_two_teensies_are_refused_with_both_names() -> None:
    with pytest.raises(PortNotFound, match=r"2 Teensies found: /dev/ttyACM0 \(serial number 1\), "
                                           r"/dev/ttyACM1 \(serial number 2\)"):
        find_teensy([Port("/dev/ttyACM0", 0x16C0, 0x0483, "1"),
                     Port("/dev/ttyACM1", 0x16C0, 0x0483, "2")])


def test_serial_auto_on_the_command_line(monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    teensy = list_ports_common.ListPortInfo("/dev/ttyACM3")
    teensy.vid, teensy.pid = 0x16C0, 0x0483
    monkeypatch.setattr(teensy_port.list_ports, "comports", lambda: [teensy])
    assert parse_args(["--serial", "auto:57600"], {}).serial.device == "/dev/ttyACM3"
    assert parse_args(["--serial", "auto:57600"], {}).serial.baud == 57600
    monkeypatch.setattr(teensy_port.list_ports, "comports", lambda: [])
    with pytest.raises(SystemExit) as exit_info:
        parse_args(["--serial", "auto"], {})
    assert exit_info.value.code == 2
    assert "--serial auto: no Teensy (USB 16c0:0483)" in capsys.readouterr().err
