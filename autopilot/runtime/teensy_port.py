"""`--serial auto`: find the vehicle's Teensy among the serial ports by its USB id.

A Teensy 4 running a USB-serial sketch enumerates as PJRC's VID:PID 16c0:0483 (a ttyACM device
on Linux). `deploy/99-reefglider-mcu.rules` gives it the stable name /dev/reefglider-mcu too;
`auto` is for a bench or a board without the rule.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from serial.tools import list_ports

TEENSY_VID = 0x16C0
TEENSY_SERIAL_PID = 0x0483


class PortInfo(Protocol):
    """The part of pyserial's ListPortInfo used here."""

    device: str
    vid: int | None
    pid: int | None
    serial_number: str | None


class PortNotFound(Exception):
    """No Teensy, or more than one: the message says which ports were seen."""


def find_teensy(ports: Iterable[PortInfo]) -> str:
    """The device path of the one Teensy among ports.

    Raises:
        PortNotFound: none, or several (each named, so one can be given with --serial).
    """
    seen = list(ports)
    teensies = [p for p in seen if p.vid == TEENSY_VID and p.pid == TEENSY_SERIAL_PID]
    if len(teensies) == 1:
        return teensies[0].device
    if not teensies:
        others = ", ".join(p.device for p in seen) or "none"
        raise PortNotFound(f"--serial auto: no Teensy (USB 16c0:0483) among the serial ports "
                           f"(seen: {others}); is it plugged in and flashed with the ReefGlider "
                           "firmware?")
    names = ", ".join(f"{p.device} (serial number {p.serial_number or '?'})" for p in teensies)
    raise PortNotFound(f"--serial auto: {len(teensies)} Teensies found: {names}; name one with "
                       "--serial DEVICE")


def find_teensy_port() -> str:
    """`find_teensy` over this machine's serial ports.

    Raises:
        PortNotFound: none, or several.
    """
    return find_teensy(list_ports.comports())
