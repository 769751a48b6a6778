"""`reefglider-gcs generate sawtooth|depth-steps|yaw ... -o FILE`."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from gcs_scripts import generators, transect_cmd
from gcs_scripts.formats import write_mission
from gcs_scripts.link import GcsError
from gcs_scripts.setpoints import SetpointMission, steps_to_items


def _depths(text: str) -> list[float]:
    try:
        return [float(part) for part in text.split(",") if part.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"depths {text!r}: a comma-separated list of m") from exc


def _write(mission: SetpointMission, out: str) -> int:
    items = steps_to_items(mission)
    write_mission(items, Path(out), mission.title)
    print(f"wrote {len(items)} items to {out}: {mission.title}")
    return 0


def run_sawtooth(args: argparse.Namespace) -> int:
    """Generate a sawtooth."""
    mission = generators.sawtooth(args.top, args.bottom, args.angle, generators.Axis(args.axis),
                                  args.legs, args.rate, args.settle, not args.one_way)
    return _write(mission, args.output)


def run_depth_steps(args: argparse.Namespace) -> int:
    """Generate depth set points."""
    return _write(generators.depth_steps(args.depths, args.hold, not args.no_back), args.output)


def run_yaw(args: argparse.Namespace) -> int:
    """Generate a yaw manoeuvre."""
    if (args.turn is None) == (args.heading is None):
        raise GcsError("give --turn DEG (relative) or --heading DEG (absolute)")
    return _write(generators.yaw(args.depth, args.hold, args.turn, args.heading), args.output)


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `generate sawtooth|depth-steps|yaw|transect`."""
    gen = sub.add_parser("generate", help="write a setpoint mission (.toml, .plan, .waypoints)",
                         description="Generate setpoint missions; the format comes from the "
                         "extension of -o.")
    kinds = gen.add_subparsers(dest="kind", required=True, metavar="KIND")

    def kind(name: str, text: str, example: str,
             func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        p = kinds.add_parser(name, parents=[common], help=text, description=text,
                             epilog=f"example: {example}",
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("-o", "--output", required=True, metavar="FILE",
                       help=".toml, .plan, .waypoints or .txt")
        p.set_defaults(func=func)
        return p

    p = kind("sawtooth", "glide between two depths at a pitch (x) or roll (y) angle",
             "reefglider-gcs generate sawtooth --top 0.4 --bottom 1.4 --angle 15 --axis x "
             "--legs 4 -o pitch_sawtooth.toml", run_sawtooth)
    p.add_argument("--top", type=float, required=True, metavar="M", help="shallow depth, m")
    p.add_argument("--bottom", type=float, required=True, metavar="M", help="deep depth, m")
    p.add_argument("--angle", type=float, required=True, metavar="DEG",
                   help="pitch (x) or roll (y) magnitude, deg")
    p.add_argument("--axis", choices=[a.value for a in generators.Axis], default="x")
    p.add_argument("--legs", type=int, default=4, help="number of legs (default 4)")
    p.add_argument("--rate", type=float, default=0.05, metavar="M_S",
                   help="vertical rate of a leg, m/s, whole mm/s (default 0.05)")
    p.add_argument("--settle", type=float, default=20.0, metavar="S",
                   help="time to tilt before each leg, s (default 20)")
    p.add_argument("--one-way", action="store_true", help="do not come back")
    default_depths = ",".join(f"{d:g}" for d in generators.PAPER_DEPTHS_M)
    p = kind("depth-steps", "go to each depth and hold it, level (the paper's depth hold)",
             "reefglider-gcs generate depth-steps --hold 60 -o depth_hold.plan", run_depth_steps)
    p.add_argument("--depths", type=_depths, default=list(generators.PAPER_DEPTHS_M),
                   metavar="M,M,...", help=f"set points, m (default {default_depths})")
    p.add_argument("--hold", type=float, default=60.0, metavar="S",
                   help="hold time at each, s (default 60)")
    p.add_argument("--no-back", action="store_true", help="do not return through the depths")
    p = kind("yaw", "hold a depth, turn (pitch-roll-pitch on board), hold",
             "reefglider-gcs generate yaw --depth 0.8 --turn 90 -o yaw.waypoints", run_yaw)
    p.add_argument("--depth", type=float, default=0.8, metavar="M", help="depth, m")
    p.add_argument("--hold", type=float, default=30.0, metavar="S", help="hold before/after, s")
    p.add_argument("--turn", type=float, metavar="DEG", help="relative turn, + = clockwise")
    p.add_argument("--heading", type=float, metavar="DEG", help="absolute heading, 0 = north")
    transect_cmd.add_transect(kinds, common)
