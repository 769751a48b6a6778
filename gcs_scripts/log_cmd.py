"""`reefglider-gcs plot LOG` and `reefglider-gcs log export RUN --csv OUT`: the run's log.bin
(DataFlash), or the ticks.rgl of runs from before it, or a .tlog for plot."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

from gcs_scripts import binlog, plot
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
    """A log.bin or a ticks.rgl (older runs) as the table of tick columns."""
    try:
        log = binlog.read_binlog(path) if binlog.is_binlog(path) else read_ticklog(path)
    except TickLogError as exc:
        raise GcsError(str(exc)) from exc
    if log.torn_bytes:
        print(f"reefglider-gcs: {path}: ignored a torn last record ({log.torn_bytes} bytes)",
              file=sys.stderr)
    return log


def _is_ticklog(path: Path) -> bool:
    try:
        if binlog.is_binlog(path):
            return True
        with path.open("rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except (OSError, TickLogError) as exc:
        raise GcsError(str(exc) if isinstance(exc, TickLogError)
                       else f"{path}: {exc.strerror}") from exc


def find_run_log(run: Path) -> Path:
    """The per-tick log of a run: RUN itself if it is a file, else RUN/log.bin, or the
    RUN/ticks.rgl of a run from before log.bin."""
    if run.is_dir() and (run / binlog.FILE_NAME).exists():
        return run / binlog.FILE_NAME
    return find_ticklog(run)


def load_record(path: Path) -> plot.FlightRecord:
    """The figure data of LOG: a log.bin, a ticks.rgl, a .tlog, or a run directory holding one
    (in that order of preference).

    Raises:
        GcsError: nothing readable at `path`.
    """
    if path.is_dir():
        ticks = find_run_log(path)
        tlogs = sorted(path.glob("*.tlog"))
        if ticks.exists():
            path = ticks
        elif tlogs:
            path = tlogs[-1]
        else:
            raise GcsError(f"{path}: no {binlog.FILE_NAME}, {FILE_NAME} or .tlog in this "
                           "directory")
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
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Export a run's per-tick log to CSV."""
    log = _read_ticks(find_run_log(Path(args.run)))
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
               "from a log.bin, a .tlog, a ticks.rgl or a run directory",
               "reefglider-gcs plot logs/20261212-072400/log.bin -o depth_hold.png", run_plot)
    p.add_argument("log", metavar="LOG")
    p.add_argument("-o", "--output", metavar="FILE.png", help="default: LOG with .png")
    p.add_argument("--size", type=parse_size, default=plot.DEFAULT_SIZE_PX, metavar="WxH",
                   help="image size in pixels (default 1200x900)")
    p.add_argument("--title", help="figure title (default: the log's name)")
    log = sub.add_parser("log", help="per-tick log tools", description="Per-tick log tools.")
    verbs = log.add_subparsers(dest="verb", required=True, metavar="VERB")
    p = parser(verbs, "export", "export a run's per-tick log to CSV (NaN as empty cells)",
               "reefglider-gcs log export logs/20261212-072400 --csv dive.csv", run_export)
    p.add_argument("run", metavar="RUN", help="a run directory, its log.bin or its ticks.rgl")
    p.add_argument("--csv", required=True, metavar="OUT")
