"""`reefglider-gcs plot LOG` and `reefglider-gcs log export RUN --csv OUT`."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

from gcs_scripts import plot, track_plot, transect_cmd
from gcs_scripts.formats import read_mission
from gcs_scripts.link import GcsError
from gcs_scripts.ticklog import (
    FILE_NAME,
    MAGIC,
    TickLog,
    TickLogError,
    export_csv,
    find_ticklog,
    read_ticklog,
)

_SIZE = re.compile(r"^(\d+)x(\d+)$")


def _read_ticks(path: Path) -> TickLog:
    try:
        log = read_ticklog(path)
    except TickLogError as exc:
        raise GcsError(str(exc)) from exc
    if log.torn_bytes:
        print(f"reefglider-gcs: {path}: ignored a torn last record ({log.torn_bytes} bytes)",
              file=sys.stderr)
    return log


def _is_ticklog(path: Path) -> bool:
    try:
        with path.open("rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError as exc:
        raise GcsError(f"{path}: {exc.strerror}") from exc


def load_record(path: Path) -> plot.FlightRecord:
    """The figure data of LOG: a .tlog, a ticks.rgl, or a run directory holding either.

    Raises:
        GcsError: nothing readable at `path`.
    """
    if path.is_dir():
        ticks = path / FILE_NAME
        tlogs = sorted(path.glob("*.tlog"))
        if ticks.exists():
            path = ticks
        elif tlogs:
            path = tlogs[-1]
        else:
            raise GcsError(f"{path}: no {FILE_NAME} or .tlog in this directory")
    if _is_ticklog(path):
        return plot.record_from_ticklog(_read_ticks(path))
    return plot.record_from_tlog(path)


def parse_size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT in pixels."""
    found = _SIZE.match(text)
    size = (int(found.group(1)), int(found.group(2))) if found else (0, 0)
    if not all(100 <= n <= 10000 for n in size):
        raise argparse.ArgumentTypeError(f"size {text!r}: use WIDTHxHEIGHT in pixels, "
                                         "100 to 10000 each, e.g. 1200x900")
    return size


def run_plot(args: argparse.Namespace) -> int:
    """Draw LOG into a PNG."""
    source = Path(args.log)
    out = Path(args.output) if args.output else source.with_suffix(".png")
    if source.is_dir() and not args.output:
        out = source / "figure.png"
    record = load_record(source)
    plot.draw(record, out, args.title or source.name, args.size)
    print(f"wrote {out} ({args.size[0]}x{args.size[1]} px)")
    if record.has("north_m"):
        track_out = out.with_name(out.stem + "-track.png")
        planned = (track_plot.planned_points(read_mission(Path(args.mission)))
                   if args.mission else [])
        truth = (None if args.truth is None
                 else track_plot.read_truth(Path(args.truth), args.truth_offset))
        track_plot.draw_track(record, track_out, args.title or source.name, planned, truth)
        print(f"wrote {track_out} (horizontal track)")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Export a run's per-tick log to CSV."""
    log = _read_ticks(find_ticklog(Path(args.run)))
    try:
        with open(args.csv, "w", encoding="utf-8", newline="") as out:
            rows = export_csv(log, out)
    except OSError as exc:
        raise GcsError(f"{args.csv}: {exc.strerror}") from exc
    print(f"wrote {rows} rows of {len(log.columns)} columns to {args.csv}")
    return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `plot` and `log export`."""

    def parser(where: argparse._SubParsersAction[argparse.ArgumentParser], name: str,
               text: str, example: str,
               func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        p = where.add_parser(name, parents=[common], help=text, description=text,
                             epilog=f"example: {example}",
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    p = parser(sub, "plot", "the paper's figure (depth, roll, pitch vs set points; pistons) "
               "from a .tlog, a ticks.rgl or a run directory, and with a position estimate "
               "the horizontal track (planned, estimated, true) beside it as NAME-track.png",
               "reefglider-gcs plot logs/run-1/ticks.rgl -o depth_hold.png", run_plot)
    p.add_argument("log", metavar="LOG")
    p.add_argument("-o", "--output", metavar="FILE.png", help="default: LOG with .png")
    p.add_argument("--size", type=parse_size, default=plot.DEFAULT_SIZE_PX, metavar="WxH",
                   help="image size in pixels (default 1200x900)")
    p.add_argument("--title", help="figure title (default: the log's name)")
    p.add_argument("--mission", metavar="FILE",
                   help="draw this mission's local-frame waypoints on the track figure")
    p.add_argument("--truth", metavar="FILE.csv",
                   help="draw a SITL --truth file's track on the track figure")
    p.add_argument("--truth-offset", type=transect_cmd.number_pair, default=(0.0, 0.0),
                   metavar="N,E",
                   help="add this to the truth (the start in the fix frame, m; 0.75,0.75 for "
                        "--fixes apriltag)")
    log = sub.add_parser("log", help="per-tick log tools", description="Per-tick log tools.")
    verbs = log.add_subparsers(dest="verb", required=True, metavar="VERB")
    p = parser(verbs, "export", "export a run's per-tick log to CSV (NaN as empty cells)",
               "reefglider-gcs log export logs/run-1 --csv run-1.csv", run_export)
    p.add_argument("run", metavar="RUN", help="a run directory or its ticks.rgl")
    p.add_argument("--csv", required=True, metavar="OUT")
