"""The paper's figures (section V): depth, roll and pitch against their targets, pistons below.

Input is either a telemetry log (`.tlog`: 8-byte big-endian microsecond time, then the MAVLink
frame, as mavutil writes and reads it) or the daemon's per-tick log (`ticks.rgl`, see ticklog).

From a .tlog: depth = -GLOBAL_POSITION_INT.relative_alt, target depth = -POSITION_TARGET_
GLOBAL_INT.alt, roll/pitch/yaw from ATTITUDE, their targets from ATTITUDE_TARGET.q, pistons from
SERVO_OUTPUT_RAW servo1..4 (1000 us = 0 mm, 2000 us = 100 mm; FL, BL, BR, FR), item changes from
MISSION_CURRENT.seq. Only the vehicle's messages are used (the first system whose HEARTBEAT is
not a ground station's); a servo output of 0 us means "unknown" and is skipped. From a per-tick
log: the daemon's columns (TickRecord) depth_m, target_depth_m, roll_rad, pitch_rad, yaw_rad,
target_roll_rad, target_pitch_rad (shown in deg), cmd_fl_mm .. cmd_fr_mm (the piston commands,
as SERVO_OUTPUT_RAW carries them) and mission_seq. Panels with no data are left out. The
horizontal position estimate (LOCAL_POSITION_NED x, y; est_north_m, est_east_m) is kept for
the track figure (gcs_scripts.track_plot).

matplotlib is the optional extra `plot`, imported only when a figure is drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gcs_scripts.angles import euler_from_quaternion
from gcs_scripts.link import GcsError, mavlink, mavutil
from gcs_scripts.ticklog import TickLog

PISTONS = ("FL", "BL", "BR", "FR")
PWM_ZERO_US = 1000.0
PWM_UNKNOWN_US = 0.0
PWM_US_PER_MM = 10.0
DEFAULT_SIZE_PX = (1200, 900)
DPI = 100

Array = npt.NDArray[np.float64]


@dataclass
class Trace:
    """Samples of one signal: times in s from the start of the log, values in the panel unit."""

    t_s: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)

    def add(self, t_s: float, value: float) -> None:
        """Append one sample."""
        self.t_s.append(t_s)
        self.values.append(value)

    def arrays(self) -> tuple[Array, Array]:
        """(times, values) as arrays."""
        return np.asarray(self.t_s, dtype=float), np.asarray(self.values, dtype=float)


@dataclass
class FlightRecord:
    """What a figure shows, from either log kind. Depth in m, angles in deg, pistons in mm."""

    traces: dict[str, Trace] = field(default_factory=dict)
    item_changes: list[tuple[float, int]] = field(default_factory=list)

    def trace(self, name: str) -> Trace:
        """The trace called `name`, created empty on first use."""
        return self.traces.setdefault(name, Trace())

    def has(self, name: str) -> bool:
        """Whether the trace exists and has samples."""
        return name in self.traces and bool(self.traces[name].t_s)

    def mark_item(self, t_s: float, seq: int) -> None:
        """Record the current mission item at t_s if it changed."""
        if not self.item_changes or self.item_changes[-1][1] != seq:
            self.item_changes.append((t_s, seq))


def record_from_tlog(path: Path) -> FlightRecord:
    """The figure data of a telemetry log.

    Raises:
        GcsError: the file cannot be opened.
    """
    try:
        log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    except OSError as exc:
        raise GcsError(f"{path}: {exc.strerror}") from exc
    record = FlightRecord()
    start: float | None = None
    vehicle: int | None = None
    try:
        while True:
            msg = log.recv_match(blocking=False)
            if msg is None:
                break
            kind = msg.get_type()
            if kind == "HEARTBEAT" and vehicle is None and msg.type != mavlink.MAV_TYPE_GCS:
                vehicle = msg.get_srcSystem()
            if vehicle is not None and msg.get_srcSystem() != vehicle:
                continue
            if start is None:
                start = msg._timestamp
            _add_message(record, msg, float(msg._timestamp - start))
    finally:
        log.close()
    return record


def _add_message(record: FlightRecord, msg: mavlink.MAVLink_message, t_s: float) -> None:
    kind = msg.get_type()
    if kind == "GLOBAL_POSITION_INT":
        record.trace("depth_m").add(t_s, -msg.relative_alt / 1000.0)
    elif kind == "POSITION_TARGET_GLOBAL_INT":
        record.trace("target_depth_m").add(t_s, -float(msg.alt))
    elif kind == "ATTITUDE":
        record.trace("roll_deg").add(t_s, math.degrees(msg.roll))
        record.trace("pitch_deg").add(t_s, math.degrees(msg.pitch))
        record.trace("yaw_deg").add(t_s, math.degrees(msg.yaw))
    elif kind == "ATTITUDE_TARGET":
        roll, pitch, _yaw = euler_from_quaternion(list(msg.q))
        record.trace("target_roll_deg").add(t_s, math.degrees(roll))
        record.trace("target_pitch_deg").add(t_s, math.degrees(pitch))
    elif kind == "SERVO_OUTPUT_RAW":
        for k, name in enumerate(PISTONS, start=1):
            us = float(getattr(msg, f"servo{k}_raw"))
            if us != PWM_UNKNOWN_US:
                record.trace(f"piston_{name.lower()}_mm").add(t_s,
                                                               (us - PWM_ZERO_US) / PWM_US_PER_MM)
    elif kind == "MISSION_CURRENT":
        record.mark_item(t_s, int(msg.seq))
    elif kind == "LOCAL_POSITION_NED":
        record.trace("north_m").add(t_s, float(msg.x))
        record.trace("east_m").add(t_s, float(msg.y))


# Per-tick log column (the daemon's TickRecord) -> (trace name, factor to the trace's unit).
_TICK_COLUMNS: dict[str, tuple[str, float]] = {
    "depth_m": ("depth_m", 1.0),
    "target_depth_m": ("target_depth_m", 1.0),
    "roll_rad": ("roll_deg", math.degrees(1.0)),
    "pitch_rad": ("pitch_deg", math.degrees(1.0)),
    "yaw_rad": ("yaw_deg", math.degrees(1.0)),
    "target_roll_rad": ("target_roll_deg", math.degrees(1.0)),
    "target_pitch_rad": ("target_pitch_deg", math.degrees(1.0)),
    **{f"cmd_{n.lower()}_mm": (f"piston_{n.lower()}_mm", 1.0) for n in PISTONS},
    "est_north_m": ("north_m", 1.0),
    "est_east_m": ("east_m", 1.0),
}


def record_from_ticklog(log: TickLog) -> FlightRecord:
    """The figure data of a per-tick log (needs the `t_s` column).

    Raises:
        GcsError: the log has no `t_s` column.
    """
    if not log.has("t_s"):
        raise GcsError("the tick log has no t_s column")
    t = log.column("t_s")
    t0 = float(t[0]) if len(t) else 0.0
    record = FlightRecord()
    for column, (name, factor) in _TICK_COLUMNS.items():
        if log.has(column):
            values = log.column(column)
            keep = ~np.isnan(values)
            record.traces[name] = Trace([float(v) - t0 for v in t[keep]],
                                        [float(v) * factor for v in values[keep]])
    if log.has("mission_seq"):
        for ts, seq in zip(t, log.column("mission_seq"), strict=True):
            if not math.isnan(seq):
                record.mark_item(float(ts) - t0, int(seq))
    return record


_PANELS: list[tuple[str, str, str]] = [
    ("depth_m", "target_depth_m", "depth (m)"),
    ("roll_deg", "target_roll_deg", "roll (deg)"),
    ("pitch_deg", "target_pitch_deg", "pitch (deg)"),
    ("yaw_deg", "", "yaw (deg)"),
]


def draw(record: FlightRecord, out: Path, title: str,
         size_px: tuple[int, int] = DEFAULT_SIZE_PX) -> None:
    """Draw the figure into a PNG of exactly `size_px` (width, height) pixels.

    Raises:
        GcsError: matplotlib is missing, or the record has nothing to plot.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise GcsError("plot needs matplotlib: pip install 'reefglider-autopilot[plot]' "
                       "(or pip install matplotlib)") from exc
    panels = [p for p in _PANELS if record.has(p[0])]
    pistons = [n for n in PISTONS if record.has(f"piston_{n.lower()}_mm")]
    rows = len(panels) + (1 if pistons else 0)
    if rows == 0:
        raise GcsError("nothing to plot: no depth, attitude or piston data in the log")
    width_px, height_px = size_px
    fig = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax, (measured, target, label) in zip(axes, panels, strict=False):
        t, v = record.trace(measured).arrays()
        ax.plot(t, v, color="tab:blue", label="measured")
        if target and record.has(target):
            tt, tv = record.trace(target).arrays()
            ax.step(tt, tv, where="post", color="tab:red", label="set point")
        if measured == "depth_m":
            ax.invert_yaxis()
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    if pistons:
        ax = axes[-1]
        for name in pistons:
            t, v = record.trace(f"piston_{name.lower()}_mm").arrays()
            ax.plot(t, v, label=name)
        ax.set_ylabel("piston (mm)")
        ax.set_ylim(-5, 105)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small", ncol=4)
    for t_s, seq in record.item_changes:
        for ax in axes:
            ax.axvline(t_s, color="tab:green", linestyle="--", linewidth=0.8)
        axes[0].annotate(str(seq), (t_s, 1.0), xycoords=("data", "axes fraction"),
                         fontsize="x-small", color="tab:green", va="bottom", ha="center",
                         rotation=90)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    try:
        fig.savefig(out, dpi=DPI, format="png")
    except OSError as exc:
        raise GcsError(f"{out}: {exc.strerror}") from exc
