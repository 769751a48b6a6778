"""`reefglider-gcs goto X Y`: glide there and hold."""

from __future__ import annotations

import argparse

from gcs_scripts import navigation
from gcs_scripts.link import Link, mavlink
from gcs_scripts.mission_cmd import upload
from gcs_scripts.mission_files import Item
from gcs_scripts.progress import progress_line
from gcs_scripts.transect_cmd import common_nav_options
from gcs_scripts.vehicle_cmd import _command, _open


def run_goto(args: argparse.Namespace) -> int:
    """Replace the stored mission with a waypoint and a loiter at X, Y, and start it."""
    items = navigation.goto(args.x, args.y, args.depth, args.radius, args.origin)
    with _open(args) as link:
        _upload(link, items)
        print(f"the stored mission is now: glide to x {args.x:g} m, y {args.y:g} m at "
              f"{args.depth:g} m, then hold there")
        _command(link, mavlink.MAV_CMD_MISSION_START, [0.0, 0.0])
    return 0


def _upload(link: Link, items: list[Item]) -> None:
    with progress_line("uploading item") as progress:
        upload(link, items, progress)


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `goto`."""
    text = ("glide to X north, Y east (m from the local origin) and hold there: replaces the "
            "stored mission with NAV_WAYPOINT + NAV_LOITER_UNLIM and starts it (armed)")
    p = sub.add_parser("goto", parents=[common], help=text, description=text,
                       epilog="example: reefglider-gcs goto 10 -2.5 --depth 3",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("x", type=float, metavar="X", help="north, m")
    p.add_argument("y", type=float, metavar="Y", help="east, m")
    p.add_argument("--depth", type=float, default=2.0, metavar="M",
                   help="depth there (the bottom of the yo), m (default 2)")
    common_nav_options(p)
    p.set_defaults(func=run_goto)
