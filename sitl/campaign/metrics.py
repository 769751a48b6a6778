"""One run's figures of merit, from the core's tick records and the plant's truth.

`TraceRecorder` is an in-process observer (`sitl.inprocess.InProcessRun(observer=...)`) that
keeps, per tick, what the figures need; `Trace.from_ticks` builds the same from lists of
records and states (for tests and other harnesses); `compute_metrics(trace)` is a plain
function of the trace. Depth is the core's frame (below where the vehicle booted, as ArduSub
zeroes it): the plant's true depth minus its depth at tick 0, against the core's target; roll
and pitch are the plant's true angles against the core's targets.

Per channel (depth, roll, pitch) the run is cut into segments, each a stretch of ticks with one
finite target. In a segment the error settles when it stays within the band (`Bands`) from
some tick to the segment's end; the ticks from there on are its hold. A step is a segment
whose target is at least one band away from where the channel was when it began.

- settling_time_s: the longest settling time of a depth step (from its first tick); None when
  a step never settled (counted in unsettled_steps) or there was no step.
- overshoot_m: the largest excursion past a depth step's target, in the step's direction.
- rms_depth_error_m: RMS depth error over every segment's hold (over its second half when it
  never settled).
- max_roll_error_deg, max_pitch_error_deg: the largest |error| over the second half of every
  segment (the steady state: a hold begins at the band's edge, so its maximum would be the
  band).
- piston_travel_mm, piston_moving_fraction, energy_j: the four motors' total travel, the
  fraction of the run each ran on average, their electrical energy.
- mission_complete, mission_time_s: MISSION_CURRENT went past the last item; from the first
  tick in AUTO to that tick.
- failsafes, failsafe_events: the failsafes that acted (names), and how many times one began.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.core.autopilot import TickRecord
from autopilot.core.failsafe import Failsafe
from autopilot.core.state import Mode
from sitl.plant import PlantState

FloatArray = NDArray[np.float64]
Metric = float | int | bool | None | list[str]

_COLUMNS = ("t_s", "depth_m", "roll_rad", "pitch_rad", "target_depth_m", "target_roll_rad",
            "target_pitch_rad", "mode", "mission_seq", "failsafe_bits", "travel_mm", "moving_s",
            "energy_j")


@dataclass(frozen=True, slots=True)
class Bands:
    """How close counts as settled.

    Attributes:
        depth_m: the depth band (m).
        angle_deg: the roll and pitch band (deg).
    """

    depth_m: float = 0.05
    angle_deg: float = 2.0


@dataclass(frozen=True, slots=True)
class Trace:
    """One run, one row per tick (arrays of equal length).

    Attributes:
        t_s: vehicle time (s).
        depth_m: true depth below the depth at tick 0 (m).
        roll_rad, pitch_rad: true roll and pitch (rad).
        target_depth_m, target_roll_rad, target_pitch_rad: the core's targets (NaN: none).
        mode: the core's mode (ArduSub numbers).
        mission_seq: MISSION_CURRENT.
        failsafe_bits: the failsafes acting.
        travel_mm, moving_s, energy_j: the four pistons' totals so far.
        mission_total: the mission's items (0 without one).
    """

    t_s: FloatArray
    depth_m: FloatArray
    roll_rad: FloatArray
    pitch_rad: FloatArray
    target_depth_m: FloatArray
    target_roll_rad: FloatArray
    target_pitch_rad: FloatArray
    mode: FloatArray
    mission_seq: FloatArray
    failsafe_bits: FloatArray
    travel_mm: FloatArray
    moving_s: FloatArray
    energy_j: FloatArray
    mission_total: int = 0

    @classmethod
    def from_ticks(cls, records: Sequence[TickRecord], states: Sequence[PlantState],
                   mission_total: int = 0) -> Trace:
        """A trace from each tick's record and the plant's state at that tick."""
        recorder = TraceRecorder(mission_total)
        for record, state in zip(records, states, strict=True):
            recorder(record, state)
        return recorder.trace()


class TraceRecorder:
    """Collects a `Trace`, one call per tick (an `InProcessRun` observer)."""

    def __init__(self, mission_total: int = 0) -> None:
        self._rows: list[tuple[float, ...]] = []
        self._boot_depth_m: float | None = None
        self._mission_total = mission_total

    def __call__(self, record: TickRecord, state: PlantState) -> None:
        if self._boot_depth_m is None:
            self._boot_depth_m = state.depth_m
        pistons = state.pistons
        self._rows.append((
            state.t_s, state.depth_m - self._boot_depth_m, state.eta[3], state.eta[4],
            record.target_depth_m, record.target_roll_rad, record.target_pitch_rad,
            float(record.mode), float(record.mission_seq), float(record.failsafe_bits),
            pistons[0].travel_mm + pistons[1].travel_mm + pistons[2].travel_mm
            + pistons[3].travel_mm,
            pistons[0].moving_s + pistons[1].moving_s + pistons[2].moving_s + pistons[3].moving_s,
            pistons[0].energy_j + pistons[1].energy_j + pistons[2].energy_j + pistons[3].energy_j,
        ))

    def trace(self) -> Trace:
        """What was recorded."""
        table = np.asarray(self._rows, dtype=np.float64).reshape(-1, len(_COLUMNS))
        columns = {name: table[:, index] for index, name in enumerate(_COLUMNS)}
        return Trace(**columns, mission_total=self._mission_total)


@dataclass(frozen=True, slots=True)
class _Segment:
    start: int
    end: int  # exclusive
    target: float
    is_step: bool
    settled_at: int | None  # index of the first tick of the hold


def _segments(value: FloatArray, target: FloatArray, band: float) -> list[_Segment]:
    finite = np.isfinite(target)
    segments = []
    index = 0
    count = len(target)
    while index < count:
        if not finite[index]:
            index += 1
            continue
        end = index + 1
        while end < count and finite[end] and target[end] == target[index]:
            end += 1
        error = value[index:end] - target[index]
        outside = np.nonzero(np.abs(error) > band)[0]
        if not len(outside):
            settled: int | None = index
        elif outside[-1] + 1 < end - index:
            settled = index + int(outside[-1]) + 1
        else:
            settled = None
        is_step = abs(value[index] - target[index]) >= band
        segments.append(_Segment(index, end, float(target[index]), is_step, settled))
        index = end
    return segments


def _hold(segments: list[_Segment]) -> list[tuple[int, int]]:
    """Index ranges of each segment's hold (its second half when it never settled)."""
    return [(s.settled_at, s.end) if s.settled_at is not None
            else ((s.start + s.end) // 2, s.end) for s in segments]


def _hold_errors(value: FloatArray, target: FloatArray, band: float) -> FloatArray:
    spans = _hold(_segments(value, target, band))
    if not spans:
        return np.zeros(0)
    return np.concatenate([value[a:b] - target[a:b] for a, b in spans])


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def compute_metrics(trace: Trace, bands: Bands = Bands()) -> dict[str, Metric]:
    """The run's figures (the module docstring defines each); None where one does not apply.

    Args:
        trace: the run.
        bands: what counts as settled.
    """
    t = trace.t_s
    duration = round(float(t[-1] - t[0]), 9) if len(t) else 0.0  # t sums 20 ms steps
    metrics: dict[str, Metric] = {"duration_s": duration}
    steps = [s for s in _segments(trace.depth_m, trace.target_depth_m, bands.depth_m)
             if s.is_step]
    settling = []
    overshoot = 0.0
    for step in steps:
        direction = math.copysign(1.0, step.target - trace.depth_m[step.start])
        past = direction * (trace.depth_m[step.start:step.end] - step.target)
        overshoot = max(overshoot, float(np.max(past, initial=0.0)))
        if step.settled_at is not None:
            settling.append(float(t[step.settled_at] - t[step.start]))
    unsettled = len(steps) - len(settling)
    metrics["settling_time_s"] = max(settling) if settling and not unsettled else None
    metrics["unsettled_steps"] = unsettled
    metrics["overshoot_m"] = overshoot if steps else None
    depth_errors = _hold_errors(trace.depth_m, trace.target_depth_m, bands.depth_m)
    metrics["rms_depth_error_m"] = (float(np.sqrt(np.mean(depth_errors**2)))
                                    if len(depth_errors) else None)
    band_rad = math.radians(bands.angle_deg)
    for name, value, target in (("roll", trace.roll_rad, trace.target_roll_rad),
                                ("pitch", trace.pitch_rad, trace.target_pitch_rad)):
        halves = [((s.start + s.end) // 2, s.end) for s in _segments(value, target, band_rad)]
        errors = (np.concatenate([value[a:b] - target[a:b] for a, b in halves]) if halves
                  else np.zeros(0))
        metrics[f"max_{name}_error_deg"] = (math.degrees(float(np.max(np.abs(errors))))
                                            if len(errors) else None)
    travel = float(trace.travel_mm[-1] - trace.travel_mm[0]) if len(t) else 0.0
    metrics["piston_travel_mm"] = travel
    moving = float(trace.moving_s[-1] - trace.moving_s[0]) if len(t) else 0.0
    metrics["piston_moving_fraction"] = moving / (4.0 * duration) if duration > 0 else 0.0
    metrics["energy_j"] = float(trace.energy_j[-1] - trace.energy_j[0]) if len(t) else 0.0
    metrics.update(_mission(trace))
    bits = trace.failsafe_bits.astype(np.int64)
    seen = int(np.bitwise_or.reduce(bits)) if len(bits) else 0
    metrics["failsafes"] = [f.name for f in Failsafe if seen & (1 << f.value)]
    began = bits & ~np.concatenate([np.zeros(1, dtype=np.int64), bits[:-1]])
    metrics["failsafe_events"] = sum(bin(int(b)).count("1") for b in began if b)
    return {name: (_finite(v) if isinstance(v, float) else v) for name, v in metrics.items()}


def _mission(trace: Trace) -> dict[str, Metric]:
    if not trace.mission_total:
        return {"mission_complete": None, "mission_time_s": None}
    done = np.nonzero(trace.mission_seq >= trace.mission_total)[0]
    auto = np.nonzero(trace.mode == Mode.AUTO)[0]
    if not len(done) or not len(auto):
        return {"mission_complete": False, "mission_time_s": None}
    return {"mission_complete": True,
            "mission_time_s": float(trace.t_s[done[0]] - trace.t_s[auto[0]])}
