"""The headless ground station's script: what `--param`, `--mission`, `--mode`, `--target-*`
and `--arm` ask of the vehicle, done over MAVLink in a fixed order.

0. `--param NAME=VALUE`: PARAM_SET (REAL32) each in the order given, as an operator's ground
   station sets a parameter; the echoed PARAM_VALUE confirms it, a PARAM_ERROR (an unknown name,
   a value out of range) ends the run with the vehicle's reason.
1. `--mission FILE`: upload (MISSION_COUNT, MISSION_ITEM_INT per request, MISSION_ACK); a
   mission with navigation items refused for want of a position source is uploaded again once
   per second of vehicle time (for at most ARM_RETRY_S) until the companion's first fix.
2. `--mode NAME`: MAV_CMD_DO_SET_MODE (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom mode).
3. `--target-depth M`: SET_POSITION_TARGET_GLOBAL_INT, alt = -M; `--target-attitude R,P`:
   SET_ATTITUDE_TARGET. Setpoints have no ACK; a refusal comes back as a STATUSTEXT.
4. `--arm` (implied by `--mission`): MAV_CMD_COMPONENT_ARM_DISARM, retried once per second of
   vehicle time while the vehicle refuses (the BNO055 needs a few seconds after power-up to
   calibrate), for at most ARM_RETRY_S of vehicle time.
5. `--mission`: MAV_CMD_MISSION_START (items 0..0: the whole mission), then a `MissionWatch`
   judges at every tick whether the last item has been reached, or the vehicle has left AUTO
   (a failsafe), which ends it.
6. `--target-depth-at T:M`: at T s of vehicle time (or as soon as the steps above are done,
   when that is later) the depth target M, in the order of T.

Each command waits for its COMMAND_ACK; a refusal ends the run with the result named. While a
request is in flight the runner's lockstep holds the plant back (`Gate`), so that in lockstep
the vehicle sees each request at the same tick from one run to the next. The script is written
against `HeadlessGcs`, so the same coroutine drives the UDP ground station of the pty run and
the in-process one (`sitl.inprocess`), whose requests are answered before they return.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, TypeVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.state import Mode
from gcs_scripts.link import enum_name
from gcs_scripts.mission_files import Item
from sitl.gcs_client import GroundStation, ParamAnswer

COMMAND_TIMEOUT_S = 5.0
"""Wall-clock time to wait for a COMMAND_ACK or the next mission-protocol message (s)."""
ARM_RETRY_S = 30.0
"""Vehicle time during which a refused arm request is repeated (s)."""
ARM_RETRY_PERIOD_S = 1.0
"""Vehicle time between two arm requests (s)."""
NAVIGATION_COMMANDS = frozenset({mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM,
                                 mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH})
LEFT_AUTO_GRACE_S = 2.0
"""Vehicle time out of AUTO after which a running mission counts as interrupted (s). The
vehicle sends a HEARTBEAT at once when its mode changes, so this only covers a HEARTBEAT that
was sent before MISSION_START took effect."""


_Answer = TypeVar("_Answer")


class ActionRefused(Exception):
    """The vehicle refused (or never answered) something the command line asked for."""


@dataclass(frozen=True, slots=True)
class GcsActions:
    """What the headless ground station asks of the vehicle.

    Attributes:
        params: (name, value) pairs to set first, in order.
        arm: arm the vehicle.
        mode: the mode to set, or None.
        target_depth_m: a depth target (m), or None.
        target_attitude_deg: (roll, pitch) targets (deg), or None.
        mission: the mission's items to upload, arm and start, or None.
        mission_file: the file they came from (for messages).
        depth_targets_at: (vehicle time s, depth m) pairs: later depth targets, by time.
    """

    params: tuple[tuple[str, float], ...] = ()
    arm: bool = False
    mode: Mode | None = None
    target_depth_m: float | None = None
    target_attitude_deg: tuple[float, float] | None = None
    mission: tuple[Item, ...] | None = None
    mission_file: Path | None = None
    depth_targets_at: tuple[tuple[float, float], ...] = ()

    @property
    def any(self) -> bool:
        """True if there is anything for the ground station to do."""
        return (bool(self.params) or self.arm or self.mode is not None
                or self.target_depth_m is not None or self.target_attitude_deg is not None
                or self.mission is not None or bool(self.depth_targets_at))


class VehicleClock(Protocol):
    """Vehicle time as the runner advances it."""

    @property
    def t_s(self) -> float:
        """Vehicle time now (s)."""

    def wait_until(self, t_s: float) -> Awaitable[None]:
        """Resolve once vehicle time reaches t_s (s)."""


class HeadlessGcs(Protocol):
    """What the script needs of a ground station (sitl.gcs_client.GcsClient and
    sitl.inprocess.InProcessGcs)."""

    async def upload_mission(self, items: Sequence[Item], timeout_s: float) -> int:
        """Upload; returns the final MAV_MISSION_RESULT. Raises TimeoutError."""
        ...

    async def command(self, command: int, params: Sequence[float], timeout_s: float) -> int:
        """COMMAND_LONG; returns the ACK's MAV_RESULT. Raises TimeoutError."""
        ...

    async def set_param(self, name: str, value: float, timeout_s: float) -> ParamAnswer:
        """PARAM_SET; returns the vehicle's answer. Raises TimeoutError."""
        ...

    def send_depth_target(self, depth_m: float) -> None:
        """A depth set point (no answer)."""
        ...

    async def synchronise(self, timeout_s: float) -> bool:
        """True once everything sent so far has been handled (False: no answer in time)."""
        ...

    def send_attitude_target(self, roll_deg: float, pitch_deg: float) -> None:
        """A roll and pitch set point (no answer)."""
        ...


class Gate:
    """Counts requests in flight; the lockstep holds the plant back while any is."""

    def __init__(self) -> None:
        self._in_flight = 0
        self._open = asyncio.Event()
        self._open.set()

    @property
    def closed(self) -> bool:
        """True while a request waits for its answer."""
        return self._in_flight > 0

    async def wait_open(self) -> None:
        """Return once no request is in flight."""
        await self._open.wait()

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """Hold the gate closed for the duration of the block."""
        self._in_flight += 1
        self._open.clear()
        try:
            yield
        finally:
            self._in_flight -= 1
            if self._in_flight == 0:
                self._open.set()


async def fly(gcs: HeadlessGcs, actions: GcsActions, clock: VehicleClock, gate: Gate,
              say: Callable[[str], None]) -> None:
    """Do what actions asks, in the order of the module docstring.

    Args:
        gcs: the connected ground station (the vehicle's heartbeat already seen).
        actions: what to do.
        clock: vehicle time.
        gate: held while each request is in flight.
        say: prints one line for the operator.

    Raises:
        ActionRefused: the vehicle refused or did not answer; the message says what and why.
    """
    for name, value in actions.params:
        await _set_param(gcs, gate, name, value)
        say(f"parameter {name} = {value:g} set")
    if actions.mission is not None:
        result = await _upload(gcs, actions.mission, clock, gate)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            raise ActionRefused(f"mission upload of {actions.mission_file} refused: "
                                f"{enum_name('MAV_MISSION_RESULT', result)}")
        say(f"mission: uploaded {len(actions.mission)} items from {actions.mission_file}")
    if actions.mode is not None:
        await _command(gcs, gate, mavlink.MAV_CMD_DO_SET_MODE,
                       (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(actions.mode)),
                       f"mode {actions.mode.name}")
        say(f"mode {actions.mode.name} accepted")
    if actions.target_depth_m is not None:
        gcs.send_depth_target(actions.target_depth_m)
        say(f"depth target {actions.target_depth_m:g} m sent")
    if actions.target_attitude_deg is not None:
        roll, pitch = actions.target_attitude_deg
        gcs.send_attitude_target(roll, pitch)
        say(f"attitude target roll {roll:g} deg, pitch {pitch:g} deg sent")
    if actions.arm or actions.mission is not None:
        await _arm(gcs, clock, gate)
        say(f"armed at t={clock.t_s:.2f} s")
    if actions.mission is not None:
        await _command(gcs, gate, mavlink.MAV_CMD_MISSION_START, (0, 0), "MISSION_START")
        say(f"mission started at t={clock.t_s:.2f} s")
    for at_s, depth_m in sorted(actions.depth_targets_at):
        if clock.t_s < at_s:
            await clock.wait_until(at_s)
        gcs.send_depth_target(depth_m)
        with gate.held():  # in lockstep, handled before the next frame, as in every run
            if not await gcs.synchronise(COMMAND_TIMEOUT_S):
                raise ActionRefused(f"the depth target {depth_m:g} m was not answered within "
                                    f"{COMMAND_TIMEOUT_S:g} s (TIMESYNC)")
        say(f"depth target {depth_m:g} m sent at t={clock.t_s:.2f} s")


def _navigates(items: Sequence[Item]) -> bool:
    """True when the mission has items that need a position source."""
    return any(item.command in NAVIGATION_COMMANDS or item.frame == mavlink.MAV_FRAME_LOCAL_NED
               for item in items)


async def _upload(gcs: HeadlessGcs, items: Sequence[Item], clock: VehicleClock,
                  gate: Gate) -> int:
    """Upload; a mission with navigation items refused UNSUPPORTED (no position source yet:
    the companion's first fix has not come) is uploaded again once per ARM_RETRY_PERIOD_S of
    vehicle time, for at most ARM_RETRY_S."""
    give_up_s = clock.t_s + ARM_RETRY_S
    while True:
        with gate.held():
            result = await _answer(gcs.upload_mission(items, COMMAND_TIMEOUT_S))
        if (result != mavlink.MAV_MISSION_UNSUPPORTED or not _navigates(items)
                or clock.t_s >= give_up_s):
            return result
        await clock.wait_until(clock.t_s + ARM_RETRY_PERIOD_S)


@dataclass(frozen=True, slots=True)
class MissionEnd:
    """How a followed mission ended.

    Attributes:
        interrupted: None when its last item was reached (or MISSION_CURRENT went past it);
            otherwise why it ended early.
    """

    interrupted: str | None


class MissionWatch:
    """Follows a started mission, judged once per tick on vehicle time from what the ground
    station has received by then (so that in lockstep it ends at the same tick in every run).

    The mission is over when its last item was reached (or MISSION_CURRENT went past it), and
    interrupted when the vehicle's HEARTBEATs have shown a mode other than AUTO (a failsafe,
    or a pilot's mode change: a mission never resumes by itself) for LEFT_AUTO_GRACE_S.

    Args:
        gcs: the ground station that started the mission.
    """

    def __init__(self, gcs: GroundStation) -> None:
        self._gcs = gcs
        self._out_since_s: float | None = None

    def check(self, t_s: float) -> MissionEnd | None:
        """The mission's end at vehicle time t_s (s), or None while it runs."""
        gcs = self._gcs
        if gcs.mission_complete:
            return MissionEnd(None)
        heartbeat = gcs.heartbeat
        if heartbeat is not None and heartbeat.custom_mode == Mode.AUTO:
            self._out_since_s = None
            return None
        if self._out_since_s is None:
            self._out_since_s = t_s
        if t_s - self._out_since_s < LEFT_AUTO_GRACE_S - 1e-9:
            return None
        mode = "no mode" if heartbeat is None else next(
            (m.name for m in Mode if m == heartbeat.custom_mode), f"mode {heartbeat.custom_mode}")
        reached = len(set(gcs.items_reached))
        return MissionEnd(f"mission interrupted at t={self._out_since_s:.2f} s after {reached} "
                          f"items: the vehicle is in {mode}, not AUTO (its STATUSTEXT says why)")


async def _answer(request: Awaitable[_Answer]) -> _Answer:
    """The vehicle's answer, a silence becoming ActionRefused."""
    try:
        return await request
    except TimeoutError as exc:
        raise ActionRefused(str(exc)) from None


async def _command(gcs: HeadlessGcs, gate: Gate, command: int, params: Sequence[float],
                   what: str) -> None:
    with gate.held():
        result = await _answer(gcs.command(command, params, COMMAND_TIMEOUT_S))
    if result != mavlink.MAV_RESULT_ACCEPTED:
        raise ActionRefused(f"{what} refused: {enum_name('MAV_RESULT', result)}")


async def _set_param(gcs: HeadlessGcs, gate: Gate, name: str, value: float) -> None:
    with gate.held():
        answer = await _answer(gcs.set_param(name, value, COMMAND_TIMEOUT_S))
    if answer.error is not None:
        raise ActionRefused(f"PARAM_SET {name}={value:g} refused: "
                            f"{enum_name('MAV_PARAM_ERROR', answer.error)} (the vehicle's "
                            f"message says why)")


async def _arm(gcs: HeadlessGcs, clock: VehicleClock, gate: Gate) -> None:
    give_up_s = clock.t_s + ARM_RETRY_S
    while True:
        with gate.held():
            result = await _answer(gcs.command(
                mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), COMMAND_TIMEOUT_S))
        if result == mavlink.MAV_RESULT_ACCEPTED:
            return
        if clock.t_s + ARM_RETRY_PERIOD_S > give_up_s:
            raise ActionRefused(f"arming refused for {ARM_RETRY_S:g} s of vehicle time "
                                f"(last answer {enum_name('MAV_RESULT', result)}; the "
                                "vehicle's PreArm message says why)")
        await clock.wait_until(clock.t_s + ARM_RETRY_PERIOD_S)
