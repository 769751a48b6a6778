"""`reefglider-gcs arm|disarm|mode|start|pause|resume|surface|depth|attitude`.

What each sends (reference 5.3), and how the answer is confirmed:

- arm, disarm: COMMAND_LONG MAV_CMD_COMPONENT_ARM_DISARM (400), p1 = 1 / 0, p2 = 21196 with
  --force. Confirmed by COMMAND_ACK, then the armed bit of the next HEARTBEAT.
- mode NAME, surface: COMMAND_LONG MAV_CMD_DO_SET_MODE (176), p1 = CUSTOM_MODE_ENABLED,
  p2 = the ArduSub custom mode. COMMAND_ACK, then HEARTBEAT.custom_mode.
- start: COMMAND_LONG MAV_CMD_MISSION_START (300), p1 = p2 = 0 (the whole mission).
  COMMAND_ACK.
- pause, resume: COMMAND_LONG MAV_CMD_DO_PAUSE_CONTINUE (193), p1 = 0 / 1. COMMAND_ACK.
- depth M: SET_POSITION_TARGET_GLOBAL_INT, frame GLOBAL_RELATIVE_ALT_INT, alt = -M, everything
  but z ignored. There is no ACK: confirmed by a POSITION_TARGET_GLOBAL_INT showing that alt.
- attitude R P: SET_ATTITUDE_TARGET, body rates and thrust ignored, the quaternion of roll R,
  pitch P and the current yaw. No ACK: confirmed by an ATTITUDE_TARGET showing R and P.

The depth and attitude targets are taken in GUIDED or ALT_HOLD; the tool says so when the
vehicle's HEARTBEAT shows another mode.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

from gcs_scripts.angles import euler_from_quaternion, quaternion_from_euler
from gcs_scripts.link import GcsError, Link, Message, enum_name, mavlink
from gcs_scripts.signing_cmd import signing_key

ARDUSUB_MODES: dict[str, int] = {
    "STABILIZE": 0,
    "ALT_HOLD": 2,
    "AUTO": 3,
    "GUIDED": 4,
    "SURFACE": 9,
    "MANUAL": 19,
}
MODE_NAMES = {number: name for name, number in ARDUSUB_MODES.items()}
TARGET_MODES = ("GUIDED", "ALT_HOLD")
FORCE_MAGIC = 21196
DEPTH_CONFIRM_M = 0.01
ATTITUDE_CONFIRM_DEG = 0.5
ATTITUDE_WAIT_S = 1.0  # for the current yaw; the daemon streams ATTITUDE at 4-10 Hz

# POSITION_TARGET_TYPEMASK: ignore everything but the z (altitude) position.
_ONLY_Z = (
    mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
# ATTITUDE_TARGET_TYPEMASK: attitude only.
_ONLY_ATTITUDE = (
    mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
)


def mode_name(custom_mode: int) -> str:
    """The ArduSub name of a custom mode, or MODE(<n>)."""
    return MODE_NAMES.get(custom_mode, f"MODE({custom_mode})")


def _open(args: argparse.Namespace) -> Link:
    link = Link(args.connect, args.source_system, args.timeout, signing_key(args))
    link.wait_vehicle()
    return link


def _command(link: Link, command: int, params: list[float]) -> None:
    """Send a command, print the vehicle's answer, raise unless ACCEPTED."""
    seen = len(link.statustexts)
    ack = link.command_long(command, params)
    result = enum_name("MAV_RESULT", int(ack.result))
    print(f"vehicle answered {enum_name('MAV_CMD', command)}: {result}")
    if int(ack.result) != mavlink.MAV_RESULT_ACCEPTED:
        said = "; ".join(link.new_statustexts(seen))
        raise GcsError(f"{result}" + (f" ({said})" if said else ""))


def _confirm_heartbeat(link: Link, test: Callable[[Message], bool], what: str) -> None:
    msg = link.receive(["HEARTBEAT"], link.deadline(), test)
    if msg is None:
        raise GcsError(f"ACCEPTED, but no HEARTBEAT showed {what} within {link.timeout_s:g} s")
    print(f"HEARTBEAT shows {what}")


def run_arm(args: argparse.Namespace) -> int:
    """Arm or disarm (args.arm) and confirm from the next heartbeat."""
    armed = bool(args.arm)
    force = FORCE_MAGIC if args.force else 0
    with _open(args) as link:
        _command(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1.0 if armed else 0.0, force])
        flag = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        _confirm_heartbeat(link, lambda m: bool(m.base_mode & flag) == armed,
                           "armed" if armed else "disarmed")
    return 0


def _set_mode(link: Link, name: str) -> None:
    number = ARDUSUB_MODES[name]
    _command(link, mavlink.MAV_CMD_DO_SET_MODE,
             [float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(number)])
    _confirm_heartbeat(link, lambda m: int(m.custom_mode) == number, f"mode {name}")


def run_mode(args: argparse.Namespace) -> int:
    """Set a mode by its ArduSub name."""
    name = args.name.upper()
    if name not in ARDUSUB_MODES:
        raise GcsError(f"unknown mode {args.name}; one of {', '.join(ARDUSUB_MODES)}")
    with _open(args) as link:
        _set_mode(link, name)
    return 0


def run_surface(args: argparse.Namespace) -> int:
    """Mode SURFACE: all pistons out."""
    with _open(args) as link:
        _set_mode(link, "SURFACE")
    return 0


def run_start(args: argparse.Namespace) -> int:
    """MAV_CMD_MISSION_START for the whole mission."""
    with _open(args) as link:
        _command(link, mavlink.MAV_CMD_MISSION_START, [0.0, 0.0])
    return 0


def run_pause(args: argparse.Namespace) -> int:
    """MAV_CMD_DO_PAUSE_CONTINUE: pause (0) or resume (1)."""
    with _open(args) as link:
        _command(link, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, [float(args.resume)])
    return 0


def _require_target_mode(link: Link) -> None:
    heartbeat = link.last_heartbeat
    mode = mode_name(int(heartbeat.custom_mode)) if heartbeat is not None else "unknown"
    if mode not in TARGET_MODES:
        raise GcsError(f"vehicle is in {mode}; it takes targets in GUIDED or ALT_HOLD "
                       "(reefglider-gcs mode ALT_HOLD)")


def _boot_ms() -> int:
    return int(time.monotonic() * 1000) & 0xFFFFFFFF


def run_depth(args: argparse.Namespace) -> int:
    """Send a depth target; confirm from POSITION_TARGET_GLOBAL_INT."""
    depth_m = float(args.metres)
    if not math.isfinite(depth_m) or depth_m < 0:
        raise GcsError("depth must be a number >= 0 (m, positive down)")
    with _open(args) as link:
        _require_target_mode(link)
        v = link.vehicle

        def send() -> None:
            link.mav.set_position_target_global_int_send(
                _boot_ms(), v.system, v.component, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                _ONLY_Z, 0, 0, -depth_m, 0, 0, 0, 0, 0, 0, 0, 0)

        send()
        msg = link.receive(["POSITION_TARGET_GLOBAL_INT"], link.deadline(),
                           lambda m: abs(-float(m.alt) - depth_m) <= DEPTH_CONFIRM_M,
                           resend=send)
    if msg is None:
        raise GcsError(f"sent; no POSITION_TARGET_GLOBAL_INT showed {depth_m:g} m within "
                       f"{args.timeout:g} s")
    print(f"POSITION_TARGET_GLOBAL_INT shows target depth {-float(msg.alt):.3f} m")
    return 0


def run_attitude(args: argparse.Namespace) -> int:
    """Send a roll/pitch target; confirm from ATTITUDE_TARGET."""
    roll_deg, pitch_deg = float(args.roll), float(args.pitch)
    for label, value in (("roll", roll_deg), ("pitch", pitch_deg)):
        if not math.isfinite(value) or abs(value) >= 90:
            raise GcsError(f"{label} must be between -90 and 90 deg")
    with _open(args) as link:
        _require_target_mode(link)
        attitude = link.receive(["ATTITUDE"], time.monotonic() + min(ATTITUDE_WAIT_S,
                                                                      link.timeout_s))
        yaw_rad = float(attitude.yaw) if attitude is not None else 0.0
        q = quaternion_from_euler(math.radians(roll_deg), math.radians(pitch_deg), yaw_rad)
        v = link.vehicle

        def send() -> None:
            link.mav.set_attitude_target_send(_boot_ms(), v.system, v.component, _ONLY_ATTITUDE,
                                              q, 0, 0, 0, 0)

        def shows_it(m: Message) -> bool:
            roll, pitch, _yaw = euler_from_quaternion(list(m.q))
            return (abs(math.degrees(roll) - roll_deg) <= ATTITUDE_CONFIRM_DEG
                    and abs(math.degrees(pitch) - pitch_deg) <= ATTITUDE_CONFIRM_DEG)

        send()
        msg = link.receive(["ATTITUDE_TARGET"], link.deadline(), shows_it, resend=send)
    if msg is None:
        raise GcsError(f"sent; no ATTITUDE_TARGET showed roll {roll_deg:g}, pitch "
                       f"{pitch_deg:g} deg within {args.timeout:g} s")
    roll, pitch, _ = euler_from_quaternion(list(msg.q))
    print(f"ATTITUDE_TARGET shows roll {math.degrees(roll):.1f} deg, "
          f"pitch {math.degrees(pitch):.1f} deg")
    return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register the vehicle commands."""

    def command(name: str, text: str, example: str,
                func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        p = sub.add_parser(name, parents=[common], help=text, description=text,
                           epilog=f"example: {example}",
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    for name, arm in (("arm", True), ("disarm", False)):
        p = command(name, f"{name} the vehicle and wait for its answer",
                    f"reefglider-gcs {name} --connect udpin:0.0.0.0:14550", run_arm)
        p.add_argument("--force", action="store_true",
                       help=f"send the force code {FORCE_MAGIC} (skips the vehicle's checks)")
        p.set_defaults(arm=arm)
    command("mode", f"set the mode: {', '.join(ARDUSUB_MODES)}",
            "reefglider-gcs mode ALT_HOLD", run_mode).add_argument("name", metavar="NAME")
    command("start", "start the mission (MAV_CMD_MISSION_START)", "reefglider-gcs start",
            run_start)
    command("pause", "pause the mission (holds depth)", "reefglider-gcs pause",
            run_pause).set_defaults(resume=0)
    command("resume", "resume a paused mission", "reefglider-gcs resume",
            run_pause).set_defaults(resume=1)
    command("surface", "mode SURFACE: all pistons out", "reefglider-gcs surface", run_surface)
    command("depth", "depth target in m (GUIDED or ALT_HOLD)", "reefglider-gcs depth 0.5",
            run_depth).add_argument("metres", metavar="M", type=float)
    p = command("attitude", "roll and pitch targets in deg (GUIDED or ALT_HOLD)",
                "reefglider-gcs attitude 0 -15", run_attitude)
    p.add_argument("roll", metavar="ROLL", type=float)
    p.add_argument("pitch", metavar="PITCH", type=float)
