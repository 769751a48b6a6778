"""`reefglider-gcs monitor`: a live one-screen view of the vehicle, refreshed in place.

`Screen` folds the vehicle's messages into what the view shows (no I/O, so tests feed it
messages); `render` makes the lines. Link quality is counted from the MAVLink sequence numbers
of every message the vehicle sends (not only the ones shown: a sender numbers all its messages
in one sequence, so counting only some would take the others for lost ones): a gap of n is n
lost packets.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

from gcs_scripts.angles import euler_from_quaternion
from gcs_scripts.link import Link, Message, enum_name, mavlink
from gcs_scripts.signing_cmd import signing_key
from gcs_scripts.vehicle_cmd import mode_name

PISTONS = ("FL", "BL", "BR", "FR")
REFRESH_S = 0.5
ONCE_WINDOW_S = 2.0
STATUS_LINES = 3
WARNING_SEVERITY = mavlink.MAV_SEVERITY_WARNING
UINT16_UNKNOWN = 0xFFFF
CLEAR = "\x1b[H\x1b[2J"


@dataclass
class LinkStats:
    """Packets received and lost, per (system, component), from sequence numbers."""

    received: int = 0
    lost: int = 0
    _last_seq: dict[tuple[int, int], int] = field(default_factory=dict)

    def count(self, source: tuple[int, int], seq: int) -> None:
        """Count one packet with MAVLink sequence number `seq` (0-255) from `source`."""
        last = self._last_seq.get(source)
        if last is not None:
            self.lost += (seq - last - 1) % 256
        self._last_seq[source] = seq
        self.received += 1

    def loss_percent(self) -> float:
        """Lost packets as a percentage of those sent, or 0 before any arrive."""
        total = self.received + self.lost
        return 100.0 * self.lost / total if total else 0.0


@dataclass
class Screen:
    """The latest of everything the view shows. Angles deg, depth m, pistons mm."""

    mode: str = "?"
    armed: bool = False
    state: str = "?"
    depth_m: float = math.nan
    target_depth_m: float = math.nan
    roll_deg: float = math.nan
    pitch_deg: float = math.nan
    yaw_deg: float = math.nan
    target_roll_deg: float = math.nan
    target_pitch_deg: float = math.nan
    pistons_mm: tuple[float, ...] = (math.nan,) * 4
    battery_v: float = math.nan
    battery_pct: int = -1
    unhealthy: tuple[str, ...] = ()
    mission_seq: int = -1
    mission_total: int = 0
    mission_state: str = ""
    statustexts: list[str] = field(default_factory=list)
    last_heartbeat_s: float = math.nan
    link: LinkStats = field(default_factory=LinkStats)

    def update(self, msg: Message, now_s: float) -> None:
        """Fold one message from the vehicle into the view; now_s is monotonic time, s."""
        self.link.count((msg.get_srcSystem(), msg.get_srcComponent()), msg.get_seq())
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.mode = mode_name(int(msg.custom_mode))
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.state = enum_name("MAV_STATE", int(msg.system_status)).removeprefix("MAV_STATE_")
            self.last_heartbeat_s = now_s
        elif kind == "GLOBAL_POSITION_INT":
            self.depth_m = -msg.relative_alt / 1000.0
        elif kind == "POSITION_TARGET_GLOBAL_INT":
            self.target_depth_m = -float(msg.alt)
        elif kind == "ATTITUDE":
            self.roll_deg, self.pitch_deg = math.degrees(msg.roll), math.degrees(msg.pitch)
            self.yaw_deg = math.degrees(msg.yaw) % 360.0
        elif kind == "ATTITUDE_TARGET":
            roll, pitch, _ = euler_from_quaternion(list(msg.q))
            self.target_roll_deg, self.target_pitch_deg = math.degrees(roll), math.degrees(pitch)
        elif kind == "SERVO_OUTPUT_RAW":
            self.pistons_mm = tuple((getattr(msg, f"servo{k}_raw") - 1000) / 10.0
                                    for k in range(1, 5))
        elif kind == "SYS_STATUS":
            self._sys_status(msg)
        elif kind == "BATTERY_STATUS":
            if msg.voltages[0] != UINT16_UNKNOWN:
                self.battery_v = sum(v for v in msg.voltages if v != UINT16_UNKNOWN) / 1000.0
            self.battery_pct = int(msg.battery_remaining)
        elif kind == "MISSION_CURRENT":
            self.mission_seq, self.mission_total = int(msg.seq), int(getattr(msg, "total", 0))
            state = int(getattr(msg, "mission_state", 0))
            self.mission_state = enum_name("MISSION_STATE", state).removeprefix("MISSION_STATE_")
        elif kind == "STATUSTEXT" and msg.severity <= WARNING_SEVERITY:
            severity = enum_name("MAV_SEVERITY", int(msg.severity)).removeprefix("MAV_SEVERITY_")
            self.statustexts = [*self.statustexts, f"{severity}: {msg.text}"][-STATUS_LINES:]

    def _sys_status(self, msg: Message) -> None:
        enabled, health = int(msg.onboard_control_sensors_enabled), int(
            msg.onboard_control_sensors_health)
        bad = enabled & ~health
        self.unhealthy = tuple(
            entry.name.removeprefix("MAV_SYS_STATUS_SENSOR_")
            for bit, entry in sorted(mavlink.enums["MAV_SYS_STATUS_SENSOR"].items())
            if bit & bad and bit & (bit - 1) == 0
        )
        if math.isnan(self.battery_v) and msg.voltage_battery != UINT16_UNKNOWN:
            self.battery_v = msg.voltage_battery / 1000.0
        if self.battery_pct < 0:
            self.battery_pct = int(msg.battery_remaining)


def _num(value: float, fmt: str) -> str:
    return "   -  " if math.isnan(value) else format(value, fmt)


def render(screen: Screen, url: str, now_s: float) -> list[str]:
    """The lines of one frame of the view."""
    age = now_s - screen.last_heartbeat_s
    link_state = "no heartbeat" if math.isnan(age) else f"heartbeat {age:.1f} s ago"
    pistons = "  ".join(f"{n} {_num(v, '5.1f')}" for n, v in zip(PISTONS, screen.pistons_mm,
                                                                   strict=True))
    mission = ("none" if screen.mission_seq < 0 else
               f"item {screen.mission_seq} of {screen.mission_total} {screen.mission_state}")
    battery = f"{_num(screen.battery_v, '.2f')} V"
    if screen.battery_pct >= 0:
        battery += f"  {screen.battery_pct} %"
    lines = [
        f"ReefGlider  {url}  {link_state}",
        f"mode   {screen.mode:10s} {'ARMED' if screen.armed else 'disarmed'}  ({screen.state})",
        f"depth  {_num(screen.depth_m, '6.3f')} m    target "
        f"{_num(screen.target_depth_m, '6.3f')} m",
        f"roll   {_num(screen.roll_deg, '6.1f')} deg  target {_num(screen.target_roll_deg, '6.1f')}"
        " deg",
        f"pitch  {_num(screen.pitch_deg, '6.1f')} deg  target "
        f"{_num(screen.target_pitch_deg, '6.1f')} deg",
        f"yaw    {_num(screen.yaw_deg, '6.1f')} deg",
        f"piston mm  {pistons}",
        f"battery {battery}",
        f"mission {mission}",
        f"failsafe/health  {', '.join(screen.unhealthy) or 'all enabled sensors healthy'}",
        f"link   {screen.link.received} packets, {screen.link.lost} lost "
        f"({screen.link.loss_percent():.1f} %)",
    ]
    lines += [f"  {text}" for text in screen.statustexts]
    return lines


def run_monitor(args: argparse.Namespace) -> int:
    """Show the view until Ctrl-C (or one frame with --once)."""
    link = Link(args.connect, args.source_system, args.timeout, signing_key(args))
    with link:
        link.wait_vehicle()
        screen = Screen()
        screen.update(link.last_heartbeat, time.monotonic())
        if args.once:
            until = time.monotonic() + min(ONCE_WINDOW_S, args.timeout)
            while (msg := link.receive(None, until)) is not None:
                screen.update(msg, time.monotonic())
            print("\n".join(render(screen, args.connect, time.monotonic())))
            return 0
        try:
            while True:
                until = time.monotonic() + REFRESH_S
                while (msg := link.receive(None, until)) is not None:
                    screen.update(msg, time.monotonic())
                sys.stdout.write(CLEAR + "\n".join(render(screen, args.connect,
                                                          time.monotonic())) + "\n")
                sys.stdout.flush()
        except KeyboardInterrupt:
            return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `monitor`."""
    p = sub.add_parser("monitor", parents=[common], help="live one-screen view of the vehicle",
                       description="Live view: mode, armed, depth and target, attitude, "
                       "pistons, battery, failsafes, mission item, link quality.",
                       epilog="example: reefglider-gcs monitor --connect udpin:0.0.0.0:14550",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--once", action="store_true",
                   help=f"print one frame after {ONCE_WINDOW_S:g} s of telemetry and exit")
    p.set_defaults(func=run_monitor)
