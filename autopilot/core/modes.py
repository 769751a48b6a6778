"""The modes' traits and their transitions, each as one table (h11 `_state.py` style).

`TRAITS` says what each mode is: closed loop (PIDs run), has a depth target, hovers (the pistons
may be held still once settled), pilot-driven (the sticks command it, so a lost GCS matters).

Theory of operation: every (current mode, requested mode) pair has an entry in `TRANSITIONS`.
An entry accepts the change provided the sensors the new mode needs are healthy
(`Requirement`); a missing requirement refuses with a reason naming it. Requesting the mode one
is already in is accepted and changes nothing. MANUAL and SURFACE need no sensor at all, so they
can always be entered: SURFACE is open loop and is the way home with every sensor dead. AUTO
needs what ALT_HOLD needs; that the vehicle is armed and has a mission to run is checked by the
Autopilot (`autopilot.core.autopilot`), because neither is a property of the modes. A pair
missing from the table is a bug, and `check_transition` raises KeyError.
"""

from __future__ import annotations

import enum
import itertools
from dataclasses import dataclass

from autopilot.core.state import Decision, Mode


@dataclass(frozen=True, slots=True)
class ModeTraits:
    """What a mode does.

    Attributes:
        closed_loop: the PIDs run (attitude targets, at least).
        depth_target: a depth is held (reported as the target depth).
        hovers: the pistons are held still once depth and attitude have settled.
        pilot_driven: the pilot's sticks command it.
    """

    closed_loop: bool = False
    depth_target: bool = False
    hovers: bool = False
    pilot_driven: bool = False


TRAITS: dict[Mode, ModeTraits] = {
    Mode.MANUAL: ModeTraits(pilot_driven=True),
    Mode.STABILIZE: ModeTraits(closed_loop=True, pilot_driven=True),
    Mode.ALT_HOLD: ModeTraits(closed_loop=True, depth_target=True, hovers=True),
    Mode.GUIDED: ModeTraits(closed_loop=True, depth_target=True, hovers=True),
    Mode.AUTO: ModeTraits(closed_loop=True, depth_target=True, hovers=True),
    Mode.SURFACE: ModeTraits(),
}


class Requirement(enum.Enum):
    """A sensor a mode needs to be entered."""

    IMU = enum.auto()
    DEPTH = enum.auto()


@dataclass(frozen=True, slots=True)
class Transition:
    """One table entry.

    Attributes:
        requires: sensors that must be healthy for the change.
    """

    requires: frozenset[Requirement] = frozenset()


_NEEDS: dict[Mode, frozenset[Requirement]] = {
    Mode.MANUAL: frozenset(),
    Mode.SURFACE: frozenset(),
    Mode.STABILIZE: frozenset({Requirement.IMU}),
    Mode.ALT_HOLD: frozenset({Requirement.IMU, Requirement.DEPTH}),
    Mode.GUIDED: frozenset({Requirement.IMU, Requirement.DEPTH}),
    Mode.AUTO: frozenset({Requirement.IMU, Requirement.DEPTH}),
}

_REQUIREMENT_REASON: dict[Requirement, str] = {
    Requirement.IMU: "IMU not healthy",
    Requirement.DEPTH: "depth sensor not healthy",
}


def _entry(current: Mode, requested: Mode) -> Transition:
    if current is requested:
        return Transition()
    return Transition(requires=_NEEDS[requested])


TRANSITIONS: dict[tuple[Mode, Mode], Transition] = {
    (current, requested): _entry(current, requested)
    for current, requested in itertools.product(Mode, Mode)
}


def check_transition(
    current: Mode, requested: Mode, imu_healthy: bool, depth_healthy: bool
) -> Decision:
    """Whether `current` may change to `requested` now.

    Args:
        current: the mode the vehicle is in.
        requested: the mode asked for.
        imu_healthy: attitude estimate usable.
        depth_healthy: depth estimate usable.

    Returns:
        Accepted, or refused with a reason naming the mode and what is missing.
    """
    entry = TRANSITIONS[(current, requested)]
    healthy = {Requirement.IMU: imu_healthy, Requirement.DEPTH: depth_healthy}
    for requirement in sorted(entry.requires, key=lambda r: r.value):
        if not healthy[requirement]:
            return Decision(False, f"{requested.name}: {_REQUIREMENT_REASON[requirement]}")
    return Decision(True)
