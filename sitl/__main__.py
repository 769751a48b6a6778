"""`reefglider-sitl` (also `python -m sitl`): argv -> RunnerConfig -> run. docs/sitl.md has the
whole story; `--help` the options."""

from __future__ import annotations

import argparse
import asyncio
import functools
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from autopilot.core.state import Mode
from autopilot.errors import VehicleFileError
from autopilot.model.hydrostatics import FRESH_WATER_KG_M3
from gcs_scripts.formats import read_mission
from gcs_scripts.mission_files import MissionFileError
from sitl import inprocess, perturb
from sitl.cli_args import number as _number
from sitl.cli_args import param_override
from sitl.environment import parse_water_density
from sitl.faults import LinkFaults
from sitl.firmware_mcu import FirmwareError
from sitl.fix_sources import SOURCES
from sitl.hardware_faults import HardwareFault, parse_fault
from sitl.headless import GcsActions
from sitl.plant import PlantConfig
from sitl.runner import (
    DEFAULT_DATA_DIR,
    DEFAULT_GCS_URL,
    DEFAULT_LOG_DIR,
    DaemonChoice,
    McuChoice,
    RunnerConfig,
    run,
)

EPILOG = """examples:
  reefglider-sitl                                   floating at the surface, real time, Ctrl-C stops
  reefglider-sitl --speedup max --duration 300 --arm --mode ALT_HOLD --target-depth 0.5
  reefglider-sitl --mission missions/depth_hold.toml --speedup max
  reefglider-sitl --mission missions/depth_hold.toml --in-process --truth t.csv
  reefglider-sitl --mission missions/depth_hold.toml --in-process --perturb mass=5,cob_x_mm=3
  reefglider-sitl --in-process --duration 60 --param CTRL_TYPE=0 --arm --mode ALT_HOLD \
      --target-depth 0.5                            the paper's mixer, whatever the default
  reefglider-sitl --open-loop 70,50,50,70 --duration 60 --speedup max --truth t.csv
  reefglider-sitl --no-autopilot                    prints the pty path for a daemon started by hand
  reefglider-sitl --mcu firmware --speedup max --duration 60 --arm --mode ALT_HOLD
                                                    the real firmware core as the MCU
"""


def _speedup(text: str) -> float | None:
    if text == "max":
        return None
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: a speed-up must be positive (or max)")
    return value


def _non_negative(text: str) -> float:
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative")
    return value


def _positive(text: str) -> float:
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not positive")
    return value


def _probability(text: str) -> float:
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a probability in 0..1")
    return value


def _water(text: str) -> float:
    try:
        return parse_water_density(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _numbers(text: str, count: int, what: str) -> tuple[float, ...]:
    parts = text.split(",")
    if len(parts) != count:
        raise argparse.ArgumentTypeError(f"{text!r}: expected {what}")
    return tuple(_number(part) for part in parts)


def _pistons(text: str) -> tuple[float, float, float, float]:
    fl, bl, br, fr = _numbers(text, 4, "four piston targets FL,BL,BR,FR in mm")
    for value in (fl, bl, br, fr):
        if not 0.0 <= value <= 100.0:
            raise argparse.ArgumentTypeError(f"{text!r}: piston targets are 0..100 mm")
    return fl, bl, br, fr


def _attitude(text: str) -> tuple[float, float]:
    roll, pitch = _numbers(text, 2, "ROLL,PITCH in degrees")
    return roll, pitch


def _perturbation(text: str) -> dict[str, float]:
    try:
        return perturb.parse(text)
    except perturb.PerturbError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _depth_at(text: str) -> tuple[float, float]:
    at_s, colon, depth = text.partition(":")
    if not colon:
        raise argparse.ArgumentTypeError(f"{text!r}: give T:M, seconds of vehicle time and "
                                         "metres of depth")
    time_s, depth_m = _number(at_s), _number(depth)
    if time_s < 0.0 or depth_m < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: the time and the depth are >= 0")
    return time_s, depth_m


def _fault(text: str) -> HardwareFault:
    try:
        return parse_fault(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _mode(text: str) -> Mode:
    try:
        return Mode[text.upper()]
    except KeyError:
        names = ", ".join(m.name for m in Mode)
        raise argparse.ArgumentTypeError(f"{text!r}: modes are {names}") from None


def _current(text: str) -> tuple[float, float, float]:
    what = "a current N,E (or N,E,D) in m/s"
    if text.count(",") == 2:
        north, east, down = _numbers(text, 3, what)
        return north, east, down
    north, east = _numbers(text, 2, what)
    return north, east, 0.0


def _sysid(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= 255:
        raise argparse.ArgumentTypeError(f"{text!r}: a system id is an integer in 1..255")
    return int(text)


def _megabytes(text: str) -> str:
    """A size in MB or "none", passed through to the daemon as given (the daemon checks how
    its log options go together, and says so if they do not)."""
    if text.strip().lower() != "none":
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not 1.0 <= value < math.inf:
            raise argparse.ArgumentTypeError(f"{text!r}: megabytes (at least 1) or 'none'")
    return text


def _realtime(text: str) -> str:
    """A SCHED_FIFO priority, 1..99, passed through to the daemon as given."""
    if not text.isdigit() or not 1 <= int(text) <= 99:
        raise argparse.ArgumentTypeError(f"{text!r}: a real-time priority, 1..99")
    return text


def build_parser() -> argparse.ArgumentParser:
    """The command line of `reefglider-sitl`."""
    parser = argparse.ArgumentParser(
        prog="reefglider-sitl", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="ReefGlider in software: the plant and MCU emulator on a pseudo-terminal, "
                    "with the autopilot daemon on its other end.")
    run = parser.add_argument_group("the simulation")
    run.add_argument("--speedup", type=_speedup, default=argparse.SUPPRESS, metavar="X|max",
                     help="real time times X (default 1); max: lockstep, as fast as the daemon "
                          "answers")
    run.add_argument("--in-process", action="store_true",
                     help="lockstep in this process: the daemon's objects driven by a plain "
                          "loop, no pty, socket or daemon process (the same truth file and tick "
                          "log as --speedup max, faster)")
    run.add_argument("--seed", type=int, default=0, help="seed of all noise (default 0)")
    run.add_argument("--duration", type=_positive, metavar="S",
                     help="simulated seconds to run, then exit 0 (default: until Ctrl-C)")
    run.add_argument("--vehicle", type=Path, metavar="FILE",
                     help="vehicle TOML (default: the packaged reefglider.toml)")
    run.add_argument("--water", type=_water, metavar="fresh|salt|KG_M3",
                     help="water density: fresh 997, salt 1025, or kg/m^3 (default fresh)")
    run.add_argument("--perturb", type=_perturbation, metavar="KEY=VALUE,...",
                     help="a plant that differs from the vehicle model, e.g. "
                          "mass=5,volume=-1,cob_x_mm=3,drag=20 (percent, or the unit the key "
                          "names; keys: " + perturb.known_keys() + ")")
    run.add_argument("--start-depth", type=_non_negative, metavar="M",
                     help="starting depth in m (default: floating at the surface)")
    run.add_argument("--truth", type=Path, metavar="FILE",
                     help="write the ground truth, one CSV row per 20 ms tick")
    run.add_argument("--current", type=_current, default=(0.0, 0.0, 0.0), metavar="N,E",
                     help="a uniform water current, north and east (and down) in m/s, e.g. "
                          "0,0.02 (default none)")
    run.add_argument("--fixes", choices=tuple(SOURCES), default="none",
                     help="position fixes a simulated companion sends the daemon over MAVLink: "
                          "apriltag (VISION_POSITION_ESTIMATE, 10 Hz, 2 cm, inside a 1.5 x 1.5 "
                          "x 3 m tank), usbl (GPS_INPUT, 1 Hz, 0.3 m, 1 s late), none (default)")
    run.add_argument("--mcu", type=McuChoice, choices=list(McuChoice), default=McuChoice.EMULATOR,
                     metavar="emulator|firmware",
                     help="the microcontroller: the Python emulator (default), or the real "
                          "firmware core built for Linux (firmware/, built on first use)")
    who = parser.add_mutually_exclusive_group()
    who.add_argument("--no-autopilot", action="store_true",
                     help="start no daemon: print the pty path and wait for one started by hand")
    who.add_argument("--open-loop", type=_pistons, metavar="FL,BL,BR,FR",
                     help="no daemon, no pty: hold the pistons at these targets (mm)")
    faults = parser.add_argument_group("link faults (on the MCU's output to the daemon)")
    faults.add_argument("--link-garbage", type=_non_negative, default=0.0, metavar="RATE",
                        help="random bytes per second of vehicle time spliced into the stream")
    faults.add_argument("--link-drop", type=_probability, default=0.0, metavar="P",
                        help="probability that a tick's frame is lost")
    faults.add_argument("--link-latency", type=_non_negative, default=0.0, metavar="MS",
                        help="delay of every frame, in ms rounded up to whole 20 ms ticks")
    hardware = parser.add_argument_group("hardware faults (on the simulated vehicle)")
    hardware.add_argument("--fault", type=_fault, action="append", default=[],
                          metavar="KIND[:ARG]@START[-END]",
                          help="inject a fault, times in s of vehicle time (repeatable): "
                               "mcu-reboot@60, stuck-pressure@30-90, stuck-imu@30-60, "
                               "piston-stuck:FL@20-80, leak@10-20, brownout:10.4@100-160")
    daemon = parser.add_argument_group("passed to the daemon")
    daemon.add_argument("--gcs", action="append", metavar="URL",
                        help=f"ground-station URL, repeatable (default {DEFAULT_GCS_URL})")
    daemon.add_argument("--data-dir", type=Path, default=DEFAULT_DATA_DIR, metavar="DIR",
                        help=f"parameters and stored mission (default ./{DEFAULT_DATA_DIR})")
    daemon.add_argument("--log-dir", type=Path, default=DEFAULT_LOG_DIR, metavar="DIR",
                        help=f"one folder of logs per run (default ./{DEFAULT_LOG_DIR})")
    daemon.add_argument("--sysid", type=_sysid, default=1, metavar="N",
                        help="MAVLink system id (default 1)")
    daemon.add_argument("--log-file-mb", type=_megabytes, metavar="MB",
                        help="a new log folder when a run's logs reach this size (the daemon's "
                             "--log-file-mb; default the daemon's)")
    daemon.add_argument("--log-max-mb", type=_megabytes, metavar="MB",
                        help="cap on the log folders together (the daemon's --log-max-mb; "
                             "default the daemon's)")
    daemon.add_argument("--realtime", type=_realtime, metavar="PRIORITY",
                        help="the daemon's --realtime: its control loop on SCHED_FIFO at this "
                             "priority, 1..99 (default the normal policy)")
    gcs = parser.add_argument_group("headless ground station (over MAVLink, as a GCS would)")
    gcs.add_argument("--param", type=param_override, action="append", default=[],
                     metavar="NAME=VALUE",
                     help="set a parameter before anything else (PARAM_SET, repeatable), e.g. "
                          "CTRL_TYPE=0; checked against the parameter table first; a pty run's "
                          "daemon stores it in --data-dir, as it stores any PARAM_SET")
    gcs.add_argument("--arm", action="store_true", help="arm (retried while the vehicle refuses)")
    gcs.add_argument("--mode", type=_mode, metavar="NAME", help="set this mode, e.g. ALT_HOLD")
    gcs.add_argument("--target-depth", type=_non_negative, metavar="M", help="depth target, m")
    gcs.add_argument("--target-attitude", type=_attitude, metavar="ROLL,PITCH",
                     help="roll and pitch targets, degrees (GUIDED)")
    gcs.add_argument("--mission", type=Path, metavar="FILE",
                     help="upload this mission (.toml, .plan, .waypoints), arm and start it; "
                          "exit 0 with a summary when it ends")
    gcs.add_argument("--target-depth-at", type=_depth_at, action="append", default=[],
                     metavar="T:M",
                     help="at T s of vehicle time, the depth target M (repeatable; after the "
                          "arming, so with --arm and a mode; not with --mission)")
    return parser


def config_from_args(args: argparse.Namespace) -> RunnerConfig:
    """The run the parsed arguments describe.

    Raises:
        MissionFileError: the mission file cannot be read.
        ValueError: a combination of options that does not go together.
    """
    given = hasattr(args, "speedup")  # absent when not on the command line
    speedup = args.speedup if given else 1.0
    if args.in_process:
        if given and args.speedup is not None:
            raise ValueError("--in-process is lockstep only: drop --speedup (or give max)")
        if args.gcs:
            raise ValueError("--in-process opens no socket: no --gcs (its ground station is "
                             "the headless one; use --speedup max to fly with QGroundControl)")
        if args.no_autopilot or args.open_loop is not None:
            raise ValueError("--in-process runs the daemon's objects itself: no "
                             "--no-autopilot or --open-loop")
        if args.mcu is McuChoice.FIRMWARE:
            raise ValueError("--in-process runs the Python MCU emulator: --mcu firmware needs "
                             "the pty lockstep (--speedup max)")
        if args.log_file_mb is not None or args.log_max_mb is not None \
                or args.realtime is not None:
            raise ValueError("--in-process starts no daemon: --log-file-mb, --log-max-mb and "
                             "--realtime are the daemon's")
        speedup = None
    if args.target_depth_at and args.mission is not None:
        raise ValueError("--target-depth-at is for a mode's depth targets: a mission sets its "
                         "own (no --mission)")
    items = None if args.mission is None else tuple(read_mission(args.mission))
    actions = GcsActions(params=tuple(args.param), arm=args.arm, mode=args.mode,
                         target_depth_m=args.target_depth,
                         target_attitude_deg=args.target_attitude, mission=items,
                         mission_file=args.mission,
                         depth_targets_at=tuple(args.target_depth_at))
    if args.open_loop is not None:
        choice = DaemonChoice.OPEN_LOOP
    elif args.no_autopilot:
        choice = DaemonChoice.BY_HAND
    else:
        choice = DaemonChoice.SPAWN
    values = args.perturb or {}
    if args.water is not None and "water_density_kg_m3" in values:
        raise ValueError("give the water's density once: --water or --perturb "
                         "water_density_kg_m3")
    base = PlantConfig(water_density_kg_m3=FRESH_WATER_KG_M3 if args.water is None
                       else args.water, current_ned_m_s=args.current)
    plant = perturb.plant_config(values, base)
    return RunnerConfig(
        speedup=speedup, seed=args.seed, duration_s=args.duration, vehicle_file=args.vehicle,
        water_density_kg_m3=plant.water_density_kg_m3, perturbation=plant.perturbation,
        current_ned_m_s=plant.current_ned_m_s, start_depth_m=args.start_depth,
        truth_file=args.truth,
        faults=LinkFaults(args.link_garbage, args.link_drop, args.link_latency),
        hardware=tuple(args.fault), fixes=args.fixes,
        daemon=choice, open_loop_mm=args.open_loop,
        gcs_urls=tuple(args.gcs) if args.gcs else (DEFAULT_GCS_URL,),
        data_dir=args.data_dir, log_dir=args.log_dir, system_id=args.sysid, actions=actions,
        mcu=args.mcu,
        daemon_options=tuple(option for name, value in (("--log-file-mb", args.log_file_mb),
                                                        ("--log-max-mb", args.log_max_mb),
                                                        ("--realtime", args.realtime))
                             if value is not None for option in (name, value)))


def main(argv: Sequence[str] | None = None) -> int:
    """Parse argv, run, return the exit status (0 clean, 1 the run failed, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        config = config_from_args(args)
    except (MissionFileError, ValueError) as exc:
        parser.error(str(exc))
    say = functools.partial(print, flush=True)
    try:
        if args.in_process:
            # The vehicle's texts are printed as "vehicle: ..." lines; the endpoint's log
            # records of them (the daemon's log file's) would say each twice.
            logging.getLogger("autopilot.protocol.gcs_endpoint").setLevel(logging.CRITICAL + 1)
            return inprocess.run(config, say)
        return asyncio.run(run(config, say))
    except (VehicleFileError, OSError, FirmwareError) as exc:
        print(f"reefglider-sitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
