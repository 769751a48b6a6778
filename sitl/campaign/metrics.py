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

The controller table's figures (docs/control.md, defined in sitl.moves) for the run's move: its
last depth step, from its first tick with the vehicle armed (a target set before arming waits
for it) to its end, with `Bands.depth_m` as the settling band and `Bands.hold_tail_s` as the
hold's window:

- move_settling_s (None when it never settled), move_overshoot_m, move_max_tilt_deg (largest
  |roll| or |pitch| from the move's start until settled), move_submerged_tilt_deg (the same from
  the first tick the vehicle was fully under the water, `Plant.fully_submerged`: without the
  attitude it floats at before it leaves the surface; None when it was not submerged before it
  settled, or the recorder had no plant to ask);
- move_bound_s, move_settling_ratio: the minimum time of the same rest-to-rest move on the
  run's own plant (sitl.bound, `move_bound_s`: from rest at the previous target, or floating at
  the pistons' stroke when the move starts from the surface), and the settling time over it;
  None unless the scenario asks for it (`bound = true`: seconds of CPU a run);
- hold_rms_m, hold_moving_fraction, hold_travel_mm_per_min: over the move's last hold_tail_s.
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
from sitl.bound import HeaveModel, minimum_time
from sitl.moves import move_figures
from sitl.plant import Plant, PlantState

FloatArray = NDArray[np.float64]
Metric = float | int | bool | None | list[str]

_COLUMNS = ("t_s", "depth_m", "roll_rad", "pitch_rad", "target_depth_m", "target_roll_rad",
            "target_pitch_rad", "mode", "mission_seq", "failsafe_bits", "travel_mm", "moving_s",
            "energy_j", "armed", "stroke_mm", "submerged")
TABLE_METRICS = ("move_settling_s", "move_bound_s", "move_settling_ratio", "move_overshoot_m",
                 "move_max_tilt_deg", "move_submerged_tilt_deg", "hold_rms_m",
                 "hold_moving_fraction", "hold_travel_mm_per_min")
"""The controller table's figures, in its order (docs/control.md)."""


@dataclass(frozen=True, slots=True)
class Bands:
    """How close counts as settled.

    Attributes:
        depth_m: the depth band (m).
        angle_deg: the roll and pitch band (deg).
        hold_tail_s: the table figures' hold window, the move's last seconds (s).
        bound: compute the move's physical bound (sitl.bound) for the run's plant.
    """

    depth_m: float = 0.05
    angle_deg: float = 2.0
    hold_tail_s: float = 30.0
    bound: bool = False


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
        armed: 1 while the vehicle is armed (None: armed throughout).
        stroke_mm: the four pistons' mean rod extension (None: not recorded).
        submerged: 1 where the vehicle was fully under the water, 0 where not, NaN: unknown (None:
            not recorded).
        boot_depth_m: the plant's true depth at tick 0, the zero of depth_m (m).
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
    armed: FloatArray | None = None
    stroke_mm: FloatArray | None = None
    submerged: FloatArray | None = None
    boot_depth_m: float = 0.0

    @classmethod
    def from_ticks(cls, records: Sequence[TickRecord], states: Sequence[PlantState],
                   mission_total: int = 0, plant: Plant | None = None) -> Trace:
        """A trace from each tick's record and the plant's state at that tick (and, given the
        plant, whether it was submerged)."""
        recorder = TraceRecorder(mission_total, plant)
        for record, state in zip(records, states, strict=True):
            recorder(record, state)
        return recorder.trace()


class TraceRecorder:
    """Collects a `Trace`, one call per tick (an `InProcessRun` observer); given the run's
    plant, also whether the vehicle was fully submerged."""

    def __init__(self, mission_total: int = 0, plant: Plant | None = None) -> None:
        self._rows: list[tuple[float, ...]] = []
        self._boot_depth_m: float | None = None
        self._mission_total = mission_total
        self._plant = plant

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
            1.0 if record.armed else 0.0,
            0.25 * (pistons[0].position_mm + pistons[1].position_mm + pistons[2].position_mm
                    + pistons[3].position_mm),
            math.nan if self._plant is None else float(self._plant.fully_submerged(state)),
        ))

    def trace(self) -> Trace:
        """What was recorded."""
        table = np.asarray(self._rows, dtype=np.float64).reshape(-1, len(_COLUMNS))
        columns = {name: table[:, index] for index, name in enumerate(_COLUMNS)}
        return Trace(**columns, mission_total=self._mission_total,
                     boot_depth_m=self._boot_depth_m or 0.0)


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


@dataclass(frozen=True, slots=True)
class DepthMove:
    """The run's move: its last depth step, from its first armed tick.

    Attributes:
        start: its first tick (index).
        end: one past its last tick.
        target_m: its target (m below the boot depth).
        previous_m: the submerged target held before it, or None (it starts floating: no target
            before it, or one within a band of the surface).
    """

    start: int
    end: int
    target_m: float
    previous_m: float | None


def depth_move(trace: Trace, bands: Bands = Bands()) -> DepthMove | None:
    """The run's last depth step from its first armed tick, or None (no step, never armed)."""
    segments = _segments(trace.depth_m, trace.target_depth_m, bands.depth_m)
    steps = [index for index, s in enumerate(segments) if s.is_step]
    if not steps:
        return None
    step = segments[steps[-1]]
    first = step.start
    if trace.armed is not None:
        armed = np.nonzero(trace.armed[step.start:step.end] > 0.5)[0]
        if not len(armed):
            return None
        first = step.start + int(armed[0])
    before = segments[steps[-1] - 1] if steps[-1] > 0 else None
    held = (before is not None and before.end == step.start
            and before.target >= bands.depth_m)  # a target at the surface is floating there
    return DepthMove(first, step.end, step.target, before.target if held and before else None)


@dataclass(frozen=True, slots=True)
class BoundMove:
    """The rest-to-rest depth change whose minimum time is a move's bound (sitl.bound).

    Attributes:
        start_depth_m: the body origin's true depth at rest at the neutral stroke (m), or None:
            floating at start_stroke_mm.
        goal_depth_m: the body origin's true goal depth (m).
        start_stroke_mm: the pistons' stroke when floating (mm; None: submerged).
    """

    start_depth_m: float | None
    goal_depth_m: float
    start_stroke_mm: float | None


def bound_move(trace: Trace, move: DepthMove) -> BoundMove:
    """The bound's problem for a run's move (the module docstring): from rest at the previous
    target, or floating at the pistons' stroke at the move's start; to its target, in the
    plant's true depths (the boot depth added)."""
    goal_m = trace.boot_depth_m + move.target_m
    if move.previous_m is not None:
        return BoundMove(trace.boot_depth_m + move.previous_m, goal_m, None)
    stroke = None if trace.stroke_mm is None else float(trace.stroke_mm[move.start])
    return BoundMove(None, goal_m, stroke)


def move_bound_s(plant: Plant, problem: BoundMove) -> float | None:
    """The minimum time of the move on the run's plant (s), or None when the plant cannot make
    it at rest (sitl.bound says why). Seconds of CPU."""
    heave = HeaveModel.from_plant(plant)
    try:
        if problem.start_depth_m is not None:
            return minimum_time(heave, problem.start_depth_m, problem.goal_depth_m).time_s
        stroke = heave.upper_mm if problem.start_stroke_mm is None else problem.start_stroke_mm
        return minimum_time(heave, heave.floating_depth_m(stroke), problem.goal_depth_m,
                            stroke).time_s
    except ValueError:
        return None


def compute_metrics(trace: Trace, bands: Bands = Bands(),
                    bound_s: float | None = None) -> dict[str, Metric]:
    """The run's figures (the module docstring defines each); None where one does not apply.

    Args:
        trace: the run.
        bands: what counts as settled.
        bound_s: the move's physical bound (`move_bound_s` of its `bound_move`), or None.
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
    metrics.update(_table(trace, bands, bound_s))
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


def _table(trace: Trace, bands: Bands, bound_s: float | None) -> dict[str, Metric]:
    """The controller table's figures of the run's move (the module docstring)."""
    move = depth_move(trace, bands)
    if move is None:
        return dict.fromkeys(TABLE_METRICS)
    span = slice(move.start, move.end)
    depth = trace.depth_m[span]
    tilt = np.degrees(np.maximum(np.abs(trace.roll_rad[span]), np.abs(trace.pitch_rad[span])))
    submerged = None if trace.submerged is None else trace.submerged[span]
    figures = move_figures(trace.t_s[span], depth, move.target_m, float(depth[0]), bands.depth_m,
                           bands.hold_tail_s, trace.travel_mm[span], tilt, submerged)
    settled = math.isfinite(figures.settling_s)
    return {
        "move_settling_s": figures.settling_s if settled else None,
        "move_bound_s": bound_s,
        "move_settling_ratio": (figures.settling_s / bound_s
                                if settled and bound_s is not None else None),
        "move_overshoot_m": figures.overshoot,
        "move_max_tilt_deg": figures.max_tilt_deg,
        "move_submerged_tilt_deg": figures.submerged_tilt_deg,
        "hold_rms_m": figures.rms_error,
        "hold_moving_fraction": figures.moving_fraction,
        "hold_travel_mm_per_min": figures.travel_mm_per_min,
    }
