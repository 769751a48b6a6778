"""The mission executor (AUTO): setpoint missions as the paper ran them, on vehicle time.

A mission is a list of ordinary MAVLink items (DESIGN.md section 6; the accepted commands and
frames are checked at upload by `autopilot.core.mission_items`). The executor runs them one after
the other, in order, and turns them into depth, roll and pitch targets; it never reads a clock
and does no I/O: every call takes `now` (vehicle s) and the measured state.

What each item means on ReefGlider (docs/missions.md says the same for operators):

- NAV_CONTINUE_AND_CHANGE_ALT (30): go to depth -z, level. Complete by param1 as MAVLink says:
  0 within the depth acceptance of the target, 1 (climbing) at or above target + acceptance,
  2 (descending) at or below target - acceptance.
- NAV_LOITER_TIME (19): go to depth -z, level, and hold it param1 s, timed from the first
  arrival within the acceptance. Latitude and longitude are ignored.
- CONDITION_DELAY (112): keep the depth, roll and pitch targets for param1 s. A climb-rate leg
  before it is not continued: its depth is held where the leg ended.
- NAV_ATTITUDE_TIME (42703): hold roll param2 and pitch param3 (deg) for param1 s from the
  item's start. param5 travels in MISSION_ITEM_INT's integer x (reference 4.6), so this project
  puts the climb rate there in mm/s, positive up (docs/operator.md): x = -50 dives at 5 cm/s.
  During such a leg there is no depth target, only the vertical speed; afterwards the depth the
  rate reaches from the leg's starting depth target (that target + rate x time) is held, so a
  leg that dives 1 m ends 1 m deeper however far the vehicle lags. With x = 0 the depth target
  is kept. This is a sawtooth leg: nose down and diving moves the vehicle forward. param4 (yaw)
  is ignored.
- CONDITION_YAW (115): turn to a heading (param4 0, param1 deg true) or by an angle (param4 1),
  param3 the direction (-1 counter-clockwise, 1 clockwise, 0 shortest / clockwise when
  relative), param2 (rate) ignored: the pace is the pistons'. Carried out as re-planned
  pitch-roll-pitch manoeuvres (`autopilot.core.yaw_manoeuvre`), depth held, level at the end.
- DO_CHANGE_SPEED (178): param2 is the vertical speed limit in m/s, both ways, for the depth
  changes of later NAV_CONTINUE_AND_CHANGE_ALT and NAV_LOITER_TIME items (climb-rate legs run at
  their own rate); the speed type (param1) does not matter. param2 -1 changes nothing, -2
  restores the default (MIS_VSPD_MAX), 0 removes the limit.
- DO_JUMP (177): jump to item param1, param2 times (-1: for ever, which upload accepts), then
  continue after the jump. Counters start full when the executor is built; `jump_to` may reset
  them (MAV_CMD_DO_SET_MISSION_CURRENT's param2).

Every item except DO_JUMP is reported reached (`drain_reached`) when it completes; DO items
complete at once. Items run strictly in sequence (no NAV/CONDITION overlap as in ArduPilot);
`autocontinue` and `current` are not used. After the last item the mission is finished and
`end_action` says what the Autopilot does next (parameter MIS_END_ACTION); the executor then
returns the same targets for ever (its configuration, inputs and outputs are
`autopilot.core.mission_types`). A failsafe, a pause or a mode change is the Autopilot's
business: the executor never resumes by itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from autopilot.core.mission_items import MM_PER_M, MissionCommand, MissionLimits, check_item
from autopilot.core.mission_types import EndAction, Measured, MissionConfig, MissionTargets
from autopilot.core.state import MissionItem
from autopilot.core.yaw_manoeuvre import YawTurn, requested_turn_rad
from autopilot.errors import MissionError


@dataclass(slots=True)
class _Run:
    """The current item's progress (mutable, private to the executor)."""

    started_s: float
    target_depth_m: float | None = None
    arrived_s: float | None = None
    vertical_speed_m_s: float | None = None
    turn: YawTurn | None = None


class MissionExecutor:
    """Runs a mission item by item. Pure: every call takes `now` (vehicle s)."""

    def __init__(self, items: Sequence[MissionItem], config: MissionConfig, *, start_seq: int,
                 now: float, measured: Measured) -> None:
        """Start a mission at `start_seq` (MISSION_START, or entering AUTO).

        Args:
            items: the stored mission, validated at upload; seq must equal the index.
            config: acceptances, limits, yaw manoeuvre and end action.
            start_seq: the first item to run.
            now: vehicle time (s).
            measured: the vehicle's state now; its depth is held until an item sets one.

        Raises:
            MissionError: an empty mission, seq not matching the index, an item upload would
                refuse (checked against the widest limits), or a start outside the mission.
        """
        self._items = tuple(items)
        if not self._items:
            raise MissionError("no mission to run")
        for index, item in enumerate(self._items):
            if item.seq != index:
                raise MissionError(f"mission item at index {index} has seq {item.seq}")
            check = check_item(item, len(self._items), MissionLimits())
            if not check.accepted:
                raise MissionError(check.reason)
        self._config = config
        self._yaw_config = config.yaw
        self._check_seq(start_seq)
        self._current = start_seq
        self._jumps_left: dict[int, int] = {}
        self._speed_limit_m_s = config.max_vertical_speed_m_s
        self._depth_m = measured.depth_m
        self._roll_rad = 0.0
        self._pitch_rad = 0.0
        self._reached: list[int] = []
        self._final: MissionTargets | None = None  # set when finished
        self._paused_s: float | None = None
        self._pause_depth_m = measured.depth_m
        self._run: _Run | None = None
        self._start_current(now, measured)

    # ----------------------------------------------------------------- progress

    @property
    def current_seq(self) -> int:
        """The item being run (MISSION_CURRENT.seq); when finished, the last item run."""
        return self._current

    @property
    def finished(self) -> bool:
        """True after the last item completed."""
        return self._final is not None

    @property
    def paused(self) -> bool:
        """True between `pause` and `resume`."""
        return self._paused_s is not None

    @property
    def end_action(self) -> EndAction | None:
        """What to do now that the mission is finished; None while it runs."""
        return self._config.end_action if self._final is not None else None

    def drain_reached(self) -> list[int]:
        """Seqs of the items completed since the last call (MISSION_ITEM_REACHED), each once."""
        reached, self._reached = self._reached, []
        return reached

    # ----------------------------------------------------------------- the step

    def step(self, now: float, measured: Measured) -> MissionTargets:
        """Advance the mission and say what to hold.

        Args:
            now: vehicle time (s).
            measured: the vehicle's state now.

        Returns:
            This tick's targets.
        """
        if self._final is not None:
            return self._final
        if self._paused_s is not None:
            return MissionTargets(self._pause_depth_m, 0.0, 0.0)
        for _ in range(2 * len(self._items) + 2):  # a loop of instant items waits for a tick
            if self._run is None:
                self._start_current(now, measured)
            if not self._advance(now, measured):
                break
            self._complete_current(now)
            if self._final is not None:
                return self._final
        return self._targets()

    # ----------------------------------------------------------------- operator

    def pause(self, now: float, measured: Measured) -> None:
        """Stop the clock of the current item and hold the current depth, level.

        Args:
            now: vehicle time (s).
            measured: the vehicle's state now (its depth is held).
        """
        if self._final is not None or self._paused_s is not None:
            return
        self._paused_s = now
        self._pause_depth_m = measured.depth_m

    def resume(self, now: float) -> None:
        """Continue the current item where it was paused (its timers skip the pause; a turn is
        re-planned from level).

        Args:
            now: vehicle time (s).
        """
        if self._paused_s is None:
            return
        paused_for_s = now - self._paused_s
        self._paused_s = None
        run = self._run
        if run is None:
            return
        run.started_s += paused_for_s
        if run.arrived_s is not None:
            run.arrived_s += paused_for_s
        if run.turn is not None:
            run.turn.interrupt(now)

    def jump_to(self, seq: int, now: float, measured: Measured, *, reset_jumps: bool = False
                ) -> None:
        """Make `seq` the current item and start it now (MISSION_SET_CURRENT,
        DO_SET_MISSION_CURRENT); the item that was running is abandoned, not reached. A finished
        mission runs again from `seq`. While paused, the item starts at `resume`.

        Args:
            seq: the item to run.
            now: vehicle time (s).
            measured: the vehicle's state now.
            reset_jumps: refill every DO_JUMP counter (DO_SET_MISSION_CURRENT param2 = 1).

        Raises:
            MissionError: no such item.
        """
        self._check_seq(seq)
        if reset_jumps:
            self._jumps_left.clear()
        if self._run is not None:
            self._end_leg(self._run, now)
        self._current = seq
        self._final = None
        self._run = None
        if self._paused_s is None:
            self._start_current(now, measured)

    # ----------------------------------------------------------------- items

    def _check_seq(self, seq: int) -> None:
        if not 0 <= seq < len(self._items):
            raise MissionError(f"no mission item {seq} (mission has {len(self._items)})")

    def _item(self) -> MissionItem:
        return self._items[self._current]

    def _start_current(self, now: float, measured: Measured) -> None:
        item = self._item()
        run = _Run(started_s=now)
        command = item.command
        if command in (MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT,
                       MissionCommand.NAV_LOITER_TIME):
            run.target_depth_m = -item.z
            self._depth_m = -item.z
            self._roll_rad = self._pitch_rad = 0.0
        elif command == MissionCommand.NAV_ATTITUDE_TIME:
            self._roll_rad = math.radians(item.param2)
            self._pitch_rad = math.radians(item.param3)
            if item.x != 0:
                run.vertical_speed_m_s = -item.x / MM_PER_M
        elif command == MissionCommand.CONDITION_YAW:
            turn = requested_turn_rad(measured.yaw_rad, math.radians(item.param1),
                                      int(item.param3), item.param4 == 1.0)
            run.turn = YawTurn(turn, self._yaw_config, now=now, yaw_rad=measured.yaw_rad)
        elif command == MissionCommand.DO_CHANGE_SPEED:
            self._change_speed(item)
        self._run = run

    def _advance(self, now: float, measured: Measured) -> bool:
        """Progress the current item; True when it is complete."""
        run = self._run
        assert run is not None, "an item is started before it advances"
        return _ADVANCE[MissionCommand(self._item().command)](self, run, now, measured)

    def _advance_change_alt(self, run: _Run, now: float, measured: Measured) -> bool:
        item = self._item()
        target_m = -item.z
        band_m = self._config.depth_acceptance_m
        if item.param1 == 1.0:  # climbing: at or above the target
            return measured.depth_m <= target_m + band_m
        if item.param1 == 2.0:  # descending: at or below it
            return measured.depth_m >= target_m - band_m
        return abs(measured.depth_m - target_m) <= band_m

    def _advance_loiter(self, run: _Run, now: float, measured: Measured) -> bool:
        item = self._item()
        if run.arrived_s is None:
            if abs(measured.depth_m + item.z) > self._config.depth_acceptance_m:
                return False
            run.arrived_s = now
        return now - run.arrived_s >= item.param1

    def _advance_timed(self, run: _Run, now: float, measured: Measured) -> bool:
        return now - run.started_s >= self._item().param1

    def _advance_yaw(self, run: _Run, now: float, measured: Measured) -> bool:
        turn = run.turn
        assert turn is not None, "CONDITION_YAW starts a turn"
        self._roll_rad, self._pitch_rad = turn.step(
            now, measured.roll_rad, measured.pitch_rad, measured.yaw_rad
        )
        return turn.done

    def _advance_instant(self, run: _Run, now: float, measured: Measured) -> bool:
        return True

    def _end_leg(self, run: _Run, now: float) -> None:
        """After a climb-rate leg, hold where its rate took the depth target."""
        if run.vertical_speed_m_s is not None:
            active_s = min(now - run.started_s, self._item().param1)
            self._depth_m = max(0.0, self._depth_m + run.vertical_speed_m_s * active_s)

    def _complete_current(self, now: float) -> None:
        item = self._item()
        run = self._run
        assert run is not None, "only a started item completes"
        self._run = None
        self._end_leg(run, now)
        if item.command == MissionCommand.DO_JUMP:
            if self._take_jump(item):
                self._current = int(item.param1)
                return
        else:
            self._reached.append(item.seq)
        if self._current + 1 < len(self._items):
            self._current += 1
            return
        self._final = MissionTargets(self._depth_m, 0.0, 0.0, None, self._speed_limit_m_s)

    def _take_jump(self, item: MissionItem) -> bool:
        left = self._jumps_left.setdefault(item.seq, int(item.param2))
        if left == 0:
            return False
        if left > 0:
            self._jumps_left[item.seq] = left - 1
        return True

    def _change_speed(self, item: MissionItem) -> None:
        if item.param2 == -1.0:
            return
        if item.param2 == -2.0:
            self._speed_limit_m_s = self._config.max_vertical_speed_m_s
        elif item.param2 == 0.0:
            self._speed_limit_m_s = None
        else:
            self._speed_limit_m_s = item.param2

    def _targets(self) -> MissionTargets:
        run = self._run
        if run is not None and run.vertical_speed_m_s is not None:
            return MissionTargets(None, self._roll_rad, self._pitch_rad, run.vertical_speed_m_s,
                                  None)
        return MissionTargets(self._depth_m, self._roll_rad, self._pitch_rad, None,
                              self._speed_limit_m_s)


_Advance = Callable[[MissionExecutor, _Run, float, Measured], bool]

_ADVANCE: dict[MissionCommand, _Advance] = {
    MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT: MissionExecutor._advance_change_alt,
    MissionCommand.NAV_LOITER_TIME: MissionExecutor._advance_loiter,
    MissionCommand.CONDITION_DELAY: MissionExecutor._advance_timed,
    MissionCommand.NAV_ATTITUDE_TIME: MissionExecutor._advance_timed,
    MissionCommand.CONDITION_YAW: MissionExecutor._advance_yaw,
    MissionCommand.DO_CHANGE_SPEED: MissionExecutor._advance_instant,
    MissionCommand.DO_JUMP: MissionExecutor._advance_instant,
}
