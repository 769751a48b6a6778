"""The horizontal track: planned waypoints, the vehicle's estimate and (in SITL) the truth.

The estimate comes from the log (`LOCAL_POSITION_NED` in a .tlog, est_north_m / est_east_m in
a per-tick log); the plan from a mission file's positional items in MAV_FRAME_LOCAL_NED (x, y
in m; global-frame items are skipped, the map being QGroundControl's); the truth from a SITL
`--truth` CSV (north_m, east_m of the plant, whose origin is the start: `--truth-offset` moves
it into the fix sources' frame, 0.75,0.75 for `--fixes apriltag`).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from gcs_scripts.link import GcsError
from gcs_scripts.mission_files import LOCAL_SCALE, MAV_FRAME_LOCAL_NED, Item
from gcs_scripts.plot import DPI, FlightRecord

POSITION_COMMANDS = frozenset({16, 17, 19})  # NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME


def planned_points(items: Sequence[Item]) -> list[tuple[float, float, float]]:
    """(north, east, radius) of the local-frame positional items, in order (m)."""
    points = []
    for item in items:
        if item.frame == MAV_FRAME_LOCAL_NED and item.command in POSITION_COMMANDS:
            radius = item.param2 if item.command == 16 else item.param3
            points.append((item.x / LOCAL_SCALE, item.y / LOCAL_SCALE, radius))
    return points


def read_truth(path: Path, offset_m: tuple[float, float]) -> tuple[list[float], list[float]]:
    """(north, east) columns of a SITL truth CSV, moved by `offset_m` (m).

    Raises:
        GcsError: the file cannot be read or has no north_m / east_m columns.
    """
    try:
        with path.open(encoding="utf-8", newline="") as stream:
            rows = list(csv.DictReader(stream))
    except OSError as exc:
        raise GcsError(f"{path}: {exc.strerror}") from exc
    if not rows or "north_m" not in rows[0] or "east_m" not in rows[0]:
        raise GcsError(f"{path}: not a SITL truth file (no north_m, east_m columns)")
    return ([float(r["north_m"]) + offset_m[0] for r in rows],
            [float(r["east_m"]) + offset_m[1] for r in rows])


def draw_track(record: FlightRecord, out: Path, title: str,
               planned: Sequence[tuple[float, float, float]] = (),
               truth: tuple[list[float], list[float]] | None = None,
               size_px: tuple[int, int] = (900, 900)) -> None:
    """Draw the horizontal track into a PNG of `size_px` pixels (east right, north up).

    Raises:
        GcsError: matplotlib is missing, or the record has no position estimate.
    """
    try:
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle
    except ImportError as exc:
        raise GcsError("plot needs matplotlib: pip install matplotlib") from exc
    if not (record.has("north_m") and record.has("east_m")):
        raise GcsError("no position estimate in the log")
    fig = Figure(figsize=(size_px[0] / DPI, size_px[1] / DPI), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    _, north = record.trace("north_m").arrays()
    _, east = record.trace("east_m").arrays()
    if planned:
        ax.plot([p[1] for p in planned], [p[0] for p in planned], "k--", marker="o",
                label="planned")
        for n, e, radius in planned:
            if radius > 0.0:
                ax.add_patch(Circle((e, n), radius, fill=False, color="tab:green"))
    if truth is not None:
        ax.plot(truth[1], truth[0], color="tab:blue", label="true")
    ax.plot(east, north, color="tab:orange", linewidth=0.8, label="estimated")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.suptitle(title)
    try:
        fig.savefig(out, dpi=DPI, format="png")
    except OSError as exc:
        raise GcsError(f"{out}: {exc.strerror}") from exc
