"""Missions flown closed loop: the Autopilot in AUTO and the SimulatedMcu in lockstep.

`MissionLoop` uploads items straight into the core (`replace_mission`), arms, starts them with
MISSION_START and runs until the mission is complete (or a time limit), recording per tick the
plant's truth, the core's targets, the current item and the pistons' travel and energy.
`figures` works out what the closing note reports for one flight.

Depth is compared in the core's depth frame: below where the pressure sensor was at boot (as
ArduSub zeroes it). The SITL vehicle boots floating with its body origin about 0.10 m under
water, so this depth is the plant's true depth minus `boot_depth_m` (harness.Loop does the same).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from autopilot.core.mission_items import MissionCommand
from autopilot.core.state import MissionItem
from gcs_scripts.formats import read_mission
from sitl.plant import Perturbation
from tests.closed_loop.harness import PERTURBED, TICK_S, Loop

MISSIONS_DIR = Path(__file__).resolve().parents[2] / "missions"
BOOT_S = 5.0  # the BNO055's accelerometer calibration reaches 3 after 4 s

# Columns of MissionLoop.rows().
T, DEPTH, ROLL, PITCH, YAW, NORTH, EAST, TRAVEL, ENERGY, SEQ, MODE, TARGET, ESTIMATE = range(13)


def mission_items(path: Path) -> tuple[MissionItem, ...]:
    """The core's items for a mission file (gcs_scripts reads every format)."""
    return tuple(MissionItem(i.seq, i.frame, i.command, i.current, i.autocontinue, i.param1,
                             i.param2, i.param3, i.param4, i.x, i.y, i.z)
                 for i in read_mission(path))


def shortened(items: Sequence[MissionItem], hold_s: float) -> tuple[MissionItem, ...]:
    """The same mission with every NAV_LOITER_TIME hold cut to at most `hold_s` (s): same set
    points, same legs, same turn."""
    return tuple(replace(item, param1=min(item.param1, hold_s))
                 if item.command == MissionCommand.NAV_LOITER_TIME else item for item in items)


class MissionLoop(Loop):
    """A Loop that flies a mission in AUTO and records what the mission figures need."""

    def __init__(self, items: Sequence[MissionItem], perturbation: Perturbation = PERTURBED,
                 params: dict[str, float] | None = None, seed: int = 1) -> None:
        super().__init__(perturbation=perturbation, params=params, seed=seed)
        self.items = tuple(items)
        self.rows_: list[tuple[float, ...]] = []
        self.reached: list[tuple[float, int]] = []
        self.texts: list[str] = []

    def start(self) -> None:
        """Boot for BOOT_S, store the mission, arm, MISSION_START from item 0."""
        self.step(BOOT_S)
        assert self.autopilot.replace_mission(self.items).accepted
        assert self.autopilot.request_arm(True, False).accepted
        decision = self.autopilot.start_mission(0)
        assert decision.accepted, decision.reason

    def step(self, seconds: float) -> None:
        """Advance core and plant by `seconds` (whole ticks), recording every tick."""
        for _ in range(round(seconds / TICK_S)):
            self._tick()

    def fly(self, limit_s: float) -> float:
        """Run until the mission is complete or `limit_s` (s of vehicle time since the start)
        has passed; returns the vehicle time at the end (s)."""
        end_s = self.mcu.state.t_s + limit_s
        while self.mcu.state.t_s < end_s and not self.complete:
            self._tick()
        return self.mcu.state.t_s

    @property
    def complete(self) -> bool:
        """MISSION_CURRENT says past the last item."""
        return self.autopilot.status().mission_current == len(self.items)

    def _tick(self) -> None:
        result = self.autopilot.tick(self.mcu.sensor_frame())
        self.mcu.apply(result.command.target_mm, result.command.flags)
        self.mcu.advance()
        state = self.mcu.state
        t_s = result.record.t_s
        self.reached.extend((t_s, seq) for seq in self.autopilot.drain_items_reached())
        self.texts.extend(m.text for m in self.autopilot.drain_messages())
        eta = state.eta
        self.rows_.append((
            state.t_s, state.depth_m - self.boot_depth_m, math.degrees(eta[3]),
            math.degrees(eta[4]), math.degrees(eta[5]), eta[0], eta[1],
            sum(p.travel_mm for p in state.pistons), sum(p.energy_j for p in state.pistons),
            result.record.mission_seq, result.record.mode, result.record.target_depth_m,
            result.record.depth_m,
        ))

    def rows(self) -> NDArray[np.float64]:
        """Columns T .. ESTIMATE (the module constants): truth depth in the core's frame (m),
        roll, pitch, yaw (deg), north, east (m), travel (mm) and energy (J) of the four
        pistons, MISSION_CURRENT, mode, the core's depth target and depth estimate (m)."""
        return np.array(self.rows_)

    def item_span(self, seq: int) -> tuple[float, float]:
        """Vehicle time (s) from when item `seq` became current to when it was reached."""
        rows = self.rows()
        running = rows[rows[:, SEQ] == seq]
        end = [t for t, s in self.reached if s == seq]
        return float(running[0, T]), end[-1]


@dataclass(frozen=True, slots=True)
class SetPoint:
    """One depth set point of a flight (NAV_LOITER_TIME), depth in the core's frame.

    Attributes:
        depth_m: the set point (m).
        arrive_s: from the depth change starting to the first time within the acceptance (s).
        settle_s: from the depth change starting until the depth stays within the acceptance
            to the end of the hold (s; inf when it is outside at the end).
        late_error_m: the largest |error| over the second half of the hold (m).
        rms_m: RMS error over the hold (m).
        hold_s: how long the hold lasted (s).
    """

    depth_m: float
    arrive_s: float
    settle_s: float
    late_error_m: float
    rms_m: float
    hold_s: float


@dataclass(frozen=True, slots=True)
class Figures:
    """One flight's figures for the closing note.

    Attributes:
        duration_s: MISSION_START to "Mission complete" (s).
        set_points: one per NAV_LOITER_TIME item.
        excursion_m: the largest horizontal distance from the start position (m).
        return_m: horizontal distance from the start at the end of the last leg (m).
        along_m: largest excursion along north (x, forward at heading 0) and east (y) (m).
        yaw_turned_deg: heading change from the mission start to its end (deg).
        travel_mm: total piston travel, four pistons (mm).
        energy_j: total piston energy (J).
        max_depth_m: deepest depth (m, core frame).
    """

    duration_s: float
    set_points: tuple[SetPoint, ...]
    excursion_m: float
    return_m: float
    along_m: tuple[float, float]
    yaw_turned_deg: float
    travel_mm: float
    energy_j: float
    max_depth_m: float


def figures(loop: MissionLoop) -> Figures:
    """The figures of a flown mission (call after `fly`)."""
    rows = loop.rows()
    started = rows[rows[:, T] >= BOOT_S]
    flown = started[started[:, SEQ] < len(loop.items)]
    north, east = flown[:, NORTH] - flown[0, NORTH], flown[:, EAST] - flown[0, EAST]
    distance = np.hypot(north, east)
    band_m = loop.params.value("MIS_DEPTH_ACC")
    set_points = []
    for item in loop.items:
        if item.command == MissionCommand.NAV_LOITER_TIME:
            set_points.append(_set_point(loop, started, item, band_m))
    yaw = np.unwrap(np.radians(flown[:, YAW]))
    return Figures(
        duration_s=float(flown[-1, T] - flown[0, T]),
        set_points=tuple(set_points),
        excursion_m=float(np.max(distance)),
        return_m=float(distance[-1]),
        along_m=(float(north[np.argmax(np.abs(north))]), float(east[np.argmax(np.abs(east))])),
        yaw_turned_deg=float(np.degrees(yaw[-1] - yaw[0])),
        travel_mm=float(flown[-1, TRAVEL] - flown[0, TRAVEL]),
        energy_j=float(flown[-1, ENERGY] - flown[0, ENERGY]),
        max_depth_m=float(np.max(flown[:, DEPTH])),
    )


def _set_point(loop: MissionLoop, rows: NDArray[np.float64], item: MissionItem, band_m: float
               ) -> SetPoint:
    """The figures of one NAV_LOITER_TIME hold, timed from when the depth change before it
    became current (from the hold's own start when the item before it is no depth change)."""
    target_m = -item.z
    before = loop.items[item.seq - 1] if item.seq > 0 else None
    change = (before is not None and before.command == MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT
              and before.z == item.z)
    t0_s = loop.item_span(item.seq - 1 if change else item.seq)[0]
    t_hold_s, t_end_s = loop.item_span(item.seq)
    span = rows[(rows[:, T] >= t0_s) & (rows[:, T] <= t_end_s)]
    error = span[:, DEPTH] - target_m
    outside = np.nonzero(np.abs(error) > band_m)[0]
    inside = np.nonzero(np.abs(error) <= band_m)[0]
    arrive_s = float(span[inside[0], T] - t0_s) if len(inside) else math.inf
    if not len(outside):
        settle_s = 0.0
    elif outside[-1] + 1 < len(span):
        settle_s = float(span[outside[-1] + 1, T] - t0_s)
    else:
        settle_s = math.inf
    hold = error[span[:, T] >= t_hold_s]
    half = hold[len(hold) // 2:]
    return SetPoint(target_m, arrive_s, settle_s, float(np.max(np.abs(half))),
                    float(np.sqrt(np.mean(hold ** 2))), t_end_s - t_hold_s)


def fly(items: Sequence[MissionItem], limit_s: float, params: dict[str, float] | None = None
        ) -> MissionLoop:
    """Boot, start and fly `items` until complete or `limit_s`."""
    loop = MissionLoop(items, params=params)
    loop.start()
    loop.fly(limit_s)
    return loop
