"""Navigation missions made from a few numbers: `goto` and the lawnmower `transect`.

Items are NAV_WAYPOINT (16) and NAV_LOITER_UNLIM (17), in MAV_FRAME_LOCAL_NED (x north, y east
in m from the vehicle's local origin, z the depth; MISSION_ITEM_INT carries x and y in m x 1e4)
or, given the global origin, in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (degE7, z = -depth), which
is what QGroundControl's Plan view draws on its map. The top of each yo is the vehicle's
NAV_TOP_DEPTH; the depth given here is the bottom, and where the waypoint is reached.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pymavlink.mavextra import gps_offset

from gcs_scripts.mission_files import (
    DEG_E7,
    LOCAL_SCALE,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_LOCAL_NED,
    Item,
    MissionFileError,
    renumber,
)

MAV_CMD_NAV_LOITER_UNLIM = 17
MAX_LINES = 200


def _item(command: int, north_m: float, east_m: float, depth_m: float, radius_m: float,
          origin_deg: tuple[float, float] | None) -> Item:
    p2, p3 = (radius_m, 0.0) if command == MAV_CMD_NAV_WAYPOINT else (0.0, radius_m)
    if origin_deg is None:
        return Item(0, MAV_FRAME_LOCAL_NED, command, 0, 1, 0.0, p2, p3, math.nan,
                    round(north_m * LOCAL_SCALE), round(east_m * LOCAL_SCALE), depth_m)
    lat, lon = gps_offset(origin_deg[0], origin_deg[1], east_m, north_m)
    return Item(0, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0.0, p2, p3, math.nan,
                round(lat * DEG_E7), round(lon * DEG_E7), -depth_m)


def _check(depth_m: float, radius_m: float) -> None:
    if not (math.isfinite(depth_m) and depth_m > 0.0):
        raise MissionFileError(f"depth {depth_m:g} m must be > 0")
    if not (math.isfinite(radius_m) and radius_m >= 0.0):
        raise MissionFileError(f"radius {radius_m:g} m must be >= 0 (0: NAV_ACCEPT)")


def goto(north_m: float, east_m: float, depth_m: float, radius_m: float,
         origin_deg: tuple[float, float] | None = None) -> list[Item]:
    """Glide to (north, east) and hover there: a waypoint, then an unlimited loiter.

    Args:
        north_m, east_m: the target in the local frame (m).
        depth_m: the bottom of the yo and the depth held there (m).
        radius_m: acceptance and loiter radius (m; 0: the vehicle's NAV_ACCEPT).
        origin_deg: the global origin (lat, lon deg) for global-frame items, None for local.
    """
    _check(depth_m, radius_m)
    return renumber([_item(MAV_CMD_NAV_WAYPOINT, north_m, east_m, depth_m, radius_m, origin_deg),
                     _item(MAV_CMD_NAV_LOITER_UNLIM, north_m, east_m, depth_m, radius_m,
                           origin_deg)])


def transect(corner_a: tuple[float, float], corner_b: tuple[float, float], spacing_m: float,
             depths_m: Sequence[float], radius_m: float, along: str = "x",
             origin_deg: tuple[float, float] | None = None) -> list[Item]:
    """A lawnmower over the rectangle with opposite corners a and b (local north, east in m):
    lines along x (north) or y (east), `spacing_m` apart, starting at corner a, each line
    flown at the next of `depths_m` (cycled), the last line's end a waypoint too.

    Raises:
        MissionFileError: a bad spacing, depth or radius, or more than MAX_LINES lines.
    """
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise MissionFileError(f"spacing {spacing_m:g} m must be > 0")
    if not depths_m:
        raise MissionFileError("give at least one depth")
    for depth in depths_m:
        _check(depth, radius_m)
    if along not in ("x", "y"):
        raise MissionFileError(f"lines along x or y, not {along!r}")
    along_axis = 0 if along == "x" else 1
    across_axis = 1 - along_axis
    across_span = corner_b[across_axis] - corner_a[across_axis]
    lines = math.floor(abs(across_span) / spacing_m + 1e-9) + 1
    if lines > MAX_LINES:
        raise MissionFileError(f"{lines} lines: at most {MAX_LINES} (a larger spacing)")
    step = math.copysign(spacing_m, across_span) if across_span else 0.0
    points: list[tuple[float, float, float]] = []
    for line in range(lines):
        across = corner_a[across_axis] + line * step
        ends = (corner_a[along_axis], corner_b[along_axis])
        if line % 2:
            ends = ends[::-1]
        depth = depths_m[line % len(depths_m)]
        for along_value in ends:
            point = [0.0, 0.0]
            point[along_axis], point[across_axis] = along_value, across
            points.append((point[0], point[1], depth))
    return renumber([_item(MAV_CMD_NAV_WAYPOINT, n, e, d, radius_m, origin_deg)
                     for n, e, d in points])
