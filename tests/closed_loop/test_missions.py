"""The paper's four experiments as mission files, flown in AUTO by the core on the SimulatedMcu
in lockstep (plant 5 % heavy, 5 % less drag, 5 % more added mass: harness.PERTURBED).

- depth_hold.toml reaches each set point within +-3 cm and holds it there. Its 60 s holds make
  it 10 minutes of vehicle time, so CI flies a faithful shortened copy (the same nine set points
  and depth changes, holds cut to 15 s); `report_missions.py` flies the full file.
- pitch_sawtooth.toml and roll_sawtooth.toml (full files, 3.5 minutes each) glide at least
  0.5 m along x and along y and come back.
- yaw.toml (full file) turns the vehicle to within 15 deg of its target heading (90 deg
  clockwise of where it pointed when the turn began) with less than 0.3 m of lateral motion.

Depths are in the core's depth frame (below the pressure sensor at boot; mission_loop.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.mission_items import MissionCommand
from autopilot.core.state import Mode
from tests.closed_loop.mission_loop import (
    DEPTH,
    EAST,
    ESTIMATE,
    MISSIONS_DIR,
    NORTH,
    SEQ,
    YAW,
    MissionLoop,
    T,
    fly,
    mission_items,
    shortened,
)

BAND_M = 0.03
SHORT_HOLD_S = 15.0


def _flown(name: str, limit_s: float, hold_s: float | None = None,
           params: dict[str, float] | None = None) -> MissionLoop:
    items = mission_items(MISSIONS_DIR / f"{name}.toml")
    loop = fly(items if hold_s is None else shortened(items, hold_s), limit_s, params)
    assert loop.complete, f"{name}: not complete after {limit_s} s"
    assert loop.texts[-1] == "Mission complete"
    assert loop.autopilot.status().mode is Mode.SURFACE  # MIS_END_ACTION's default
    assert [seq for _, seq in loop.reached] == [
        i.seq for i in loop.items if i.command != MissionCommand.DO_JUMP]
    return loop


@pytest.fixture(scope="module")
def depth_hold() -> MissionLoop:
    return _flown("depth_hold", 400.0, SHORT_HOLD_S)


@pytest.fixture(scope="module")
def pitch_sawtooth() -> MissionLoop:
    return _flown("pitch_sawtooth", 300.0)


@pytest.fixture(scope="module")
def roll_sawtooth() -> MissionLoop:
    return _flown("roll_sawtooth", 300.0)


@pytest.fixture(scope="module")
def yaw() -> MissionLoop:
    return _flown("yaw", 300.0)


def _holds(loop: MissionLoop) -> list[tuple[float, np.ndarray]]:
    """(set point m, rows of its NAV_LOITER_TIME hold) for every hold of the mission."""
    rows = loop.rows()
    out = []
    for item in loop.items:
        if item.command == MissionCommand.NAV_LOITER_TIME:
            t0_s, t1_s = loop.item_span(item.seq)
            out.append((-item.z, rows[(rows[:, T] >= t0_s) & (rows[:, T] <= t1_s)]))
    return out


def test_depth_hold_reaches_and_holds_each_set_point(depth_hold: MissionLoop) -> None:
    holds = _holds(depth_hold)
    assert [depth for depth, _ in holds] == [0.17, 0.27, 0.38, 0.48, 0.58, 0.48, 0.38, 0.27, 0.17]
    for depth_m, rows in holds:
        duration_s = rows[-1, T] - rows[0, T]
        assert duration_s == pytest.approx(SHORT_HOLD_S, abs=0.05)
        error = np.abs(rows[:, DEPTH] - depth_m)
        assert error[0] <= BAND_M + 0.005, (depth_m, error[0])  # arrived (by the estimate)
        # within the band from the first third of the hold to its end
        settled = error[rows[:, T] >= rows[0, T] + SHORT_HOLD_S / 3.0]
        assert np.max(settled) < BAND_M, (depth_m, np.max(settled))
        # the core's depth agrees with the truth in its frame (zeroed at boot)
        np.testing.assert_allclose(rows[:, ESTIMATE], rows[:, DEPTH], atol=0.015)


def test_pitch_sawtooth_glides_along_x_and_back(pitch_sawtooth: MissionLoop) -> None:
    _glides(pitch_sawtooth, along=NORTH, across=EAST)


def test_roll_sawtooth_glides_along_y_and_back(roll_sawtooth: MissionLoop) -> None:
    _glides(roll_sawtooth, along=EAST, across=NORTH)


def _glides(loop: MissionLoop, along: int, across: int) -> None:
    rows = loop.rows()
    flown = rows[rows[:, SEQ] < len(loop.items)]
    start = flown[0]
    out = flown[:, along] - start[along]
    far = int(np.argmax(np.abs(out)))
    assert abs(out[far]) >= 0.5, out[far]
    assert abs(out[far] - out[-1]) >= 0.5, (out[far], out[-1])  # and back ...
    assert abs(out[-1]) < 0.5 * abs(out[far]), (out[far], out[-1])  # ... nearer the start
    assert np.max(np.abs(flown[:, across] - start[across])) < 0.5 * abs(out[far])
    assert np.max(flown[:, DEPTH]) > 1.3  # the legs went down to the bottom set point


def test_yaw_turns_to_its_heading_on_the_spot(yaw: MissionLoop) -> None:
    rows = yaw.rows()
    turn = next(i for i in yaw.items if i.command == MissionCommand.CONDITION_YAW)
    t0_s, _ = yaw.item_span(turn.seq)
    heading_rad = np.unwrap(np.radians(rows[:, YAW]))
    started = heading_rad[rows[:, T] >= t0_s][0]
    goal = started + math.radians(turn.param1)
    assert turn.param4 == 1.0 and turn.param3 in (0.0, 1.0)  # relative, clockwise
    left_deg = math.degrees(heading_rad[rows[:, SEQ] < len(yaw.items)][-1] - goal)
    assert abs(left_deg) < 15.0, left_deg
    flown = rows[(rows[:, T] >= yaw.item_span(0)[0]) & (rows[:, SEQ] < len(yaw.items))]
    lateral = np.hypot(flown[:, NORTH] - flown[0, NORTH], flown[:, EAST] - flown[0, EAST])
    assert np.max(lateral) < 0.3, np.max(lateral)
