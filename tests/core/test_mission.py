"""The mission executor on simulated time: every item, jumps, pause and resume, jump_to, the end
action, the depth reference shaper, and a depth-hold mission round a first-order fake vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.mission import MissionExecutor
from autopilot.core.mission_items import Frame, MissionCommand
from autopilot.core.mission_types import (
    EndAction,
    Measured,
    MissionConfig,
    MissionTargets,
    shape_depth_reference,
)
from autopilot.core.state import MissionItem
from autopilot.errors import MissionError

DEG = math.pi / 180.0
CONFIG = MissionConfig()


def item(seq: int, command: MissionCommand, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0,
         p4: float = 0.0, x: int = 0, depth_m: float = 0.0) -> MissionItem:
    depth_item = command in (MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT,
                             MissionCommand.NAV_LOITER_TIME)
    frame = Frame.GLOBAL_RELATIVE_ALT_INT if depth_item else Frame.MISSION
    return MissionItem(seq, int(frame), int(command), int(seq == 0), 1, p1, p2, p3, p4, x, 0,
                       -depth_m)


def at(depth_m: float, roll_rad: float = 0.0, pitch_rad: float = 0.0, yaw_rad: float = 0.0
       ) -> Measured:
    return Measured(depth_m, roll_rad, pitch_rad, yaw_rad)


def change_alt(seq: int, depth_m: float, how: float = 0.0) -> MissionItem:
    return item(seq, MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, p1=how, depth_m=depth_m)


def delay(seq: int, seconds: float) -> MissionItem:
    return item(seq, MissionCommand.CONDITION_DELAY, p1=seconds)


def executor(items: list[MissionItem], config: MissionConfig = CONFIG, start_seq: int = 0,
             depth_m: float = 0.2) -> MissionExecutor:
    return MissionExecutor(items, config, start_seq=start_seq, now=0.0, measured=at(depth_m))


# ----------------------------------------------------------------- items


def test_change_alt_goes_level_to_depth_and_completes_in_the_band() -> None:
    ex = executor([change_alt(0, 0.58), delay(1, 10.0)])
    targets = ex.step(1.0, at(0.20, 0.1, -0.1))
    assert targets == MissionTargets(0.58, 0.0, 0.0, None, 0.05)
    assert ex.step(50.0, at(0.549)).depth_m == 0.58  # 3.1 cm short
    assert ex.current_seq == 0 and ex.drain_reached() == []
    ex.step(51.0, at(0.551))
    assert ex.current_seq == 1
    assert ex.drain_reached() == [0]
    assert ex.drain_reached() == []


def test_change_alt_climbing_and_descending_complete_past_the_target() -> None:
    climbing = executor([change_alt(0, 0.17, how=1.0), delay(1, 1.0)], depth_m=0.58)
    assert climbing.step(1.0, at(0.58)).max_vertical_speed_m_s == 0.05
    climbing.step(2.0, at(0.201))
    assert climbing.current_seq == 0
    climbing.step(3.0, at(0.10))  # far above: still "at or above"
    assert climbing.current_seq == 1
    descending = executor([change_alt(0, 0.58, how=2.0), delay(1, 1.0)])
    descending.step(1.0, at(0.549))
    assert descending.current_seq == 0
    descending.step(2.0, at(0.70))
    assert descending.current_seq == 1
    neutral = executor([change_alt(0, 0.58), delay(1, 1.0)])
    neutral.step(1.0, at(0.70))
    assert neutral.current_seq == 0  # 12 cm past is outside the band


def test_loiter_times_from_arrival() -> None:
    ex = executor([item(0, MissionCommand.NAV_LOITER_TIME, p1=5.0, depth_m=0.4), delay(1, 1.0)])
    assert ex.step(1.0, at(0.2)) == MissionTargets(0.4, 0.0, 0.0, None, 0.05)
    ex.step(10.0, at(0.375))  # arrives (2.5 cm out) at t = 10 s
    ex.step(14.9, at(0.45))  # leaving the band does not stop the clock
    assert ex.current_seq == 0
    ex.step(15.0, at(0.41))
    assert (ex.current_seq, ex.drain_reached()) == (1, [0])


def test_delay_keeps_the_targets_it_finds() -> None:
    ex = executor([change_alt(0, 0.3),
                   item(1, MissionCommand.NAV_ATTITUDE_TIME, p1=2.0, p2=10.0, p3=-15.0),
                   delay(2, 4.0), delay(3, 1.0)])
    ex.step(0.0, at(0.3))
    ex.step(2.0, at(0.3))  # the attitude leg ends at 2 s
    targets = ex.step(2.0, at(0.3))
    assert ex.current_seq == 2 and targets.depth_m == 0.3
    np.testing.assert_allclose((targets.roll_rad, targets.pitch_rad), (10.0 * DEG, -15.0 * DEG))
    assert ex.step(5.9, at(0.3)) == targets
    ex.step(6.0, at(0.3))
    assert ex.current_seq == 3
    assert ex.drain_reached() == [0, 1, 2]


def test_attitude_time_holds_roll_and_pitch_and_keeps_the_depth() -> None:
    ex = executor([item(0, MissionCommand.NAV_ATTITUDE_TIME, p1=30.0, p2=-5.0, p3=12.0),
                   delay(1, 1.0)], depth_m=0.45)
    targets = ex.step(0.5, at(0.44))
    np.testing.assert_allclose((targets.roll_rad, targets.pitch_rad), (-5.0 * DEG, 12.0 * DEG))
    assert targets.depth_m == 0.45 and targets.vertical_speed_m_s is None
    ex.step(29.99, at(0.44))
    assert ex.current_seq == 0
    ex.step(30.0, at(0.44))
    assert ex.current_seq == 1


def test_climb_rate_leg_dives_at_its_rate_then_holds_where_the_rate_took_it() -> None:
    leg = item(0, MissionCommand.NAV_ATTITUDE_TIME, p1=20.0, p3=-15.0, x=-35)
    ex = executor([leg, delay(1, 5.0)], depth_m=0.2)
    targets = ex.step(1.0, at(0.2))
    assert targets.depth_m is None and targets.max_vertical_speed_m_s is None
    assert targets.vertical_speed_m_s == pytest.approx(0.035)  # x = -35 mm/s: diving
    np.testing.assert_allclose(targets.pitch_rad, -15.0 * DEG)
    after = ex.step(20.0, at(0.78))  # lagging 12 cm behind the ramp
    assert ex.current_seq == 1 and ex.drain_reached() == [0]
    assert after.depth_m == pytest.approx(0.2 + 0.035 * 20.0)
    assert after.vertical_speed_m_s is None
    np.testing.assert_allclose(after.pitch_rad, -15.0 * DEG)  # the delay keeps the attitude


def test_climb_rate_leg_is_not_held_to_the_depth_change_limit() -> None:
    items = [item(0, MissionCommand.DO_CHANGE_SPEED, p1=2.0, p2=0.02, p3=-1.0),
             item(1, MissionCommand.NAV_ATTITUDE_TIME, p1=20.0, p3=15.0, x=80), delay(2, 1.0)]
    targets = executor(items, depth_m=0.6).step(0.0, at(0.6))
    assert targets.vertical_speed_m_s == pytest.approx(-0.08)  # climbing at 8 cm/s


def test_change_speed_sets_the_vertical_speed_limit() -> None:
    items = [item(0, MissionCommand.DO_CHANGE_SPEED, p1=2.0, p2=0.02, p3=-1.0),
             change_alt(1, 0.5), change_alt(2, 0.3),
             item(3, MissionCommand.DO_CHANGE_SPEED, p1=0.0, p2=0.0, p3=-1.0), change_alt(4, 0.5),
             item(5, MissionCommand.DO_CHANGE_SPEED, p1=1.0, p2=-2.0, p3=-1.0), change_alt(6, 0.3),
             item(7, MissionCommand.DO_CHANGE_SPEED, p1=1.0, p2=-1.0, p3=-1.0), change_alt(8, 0.5)]
    ex = executor(items, depth_m=0.3)
    assert ex.step(0.0, at(0.3)).max_vertical_speed_m_s == pytest.approx(0.02)  # deeper
    assert ex.step(1.0, at(0.5)).max_vertical_speed_m_s == pytest.approx(0.02)  # shallower
    assert ex.step(2.0, at(0.3)).max_vertical_speed_m_s is None  # 0: no limit
    assert ex.step(3.0, at(0.5)).max_vertical_speed_m_s == pytest.approx(0.05)  # -2: default
    assert ex.current_seq == 6
    assert ex.step(4.0, at(0.3)).max_vertical_speed_m_s == pytest.approx(0.05)  # -1: unchanged
    assert ex.current_seq == 8
    assert ex.drain_reached() == [0, 1, 2, 3, 4, 5, 6, 7]


# ----------------------------------------------------------------- jumps


def test_jump_repeats_then_continues() -> None:
    items = [delay(0, 1.0), delay(1, 1.0), item(2, MissionCommand.DO_JUMP, p1=0.0, p2=2.0),
             delay(3, 1.0)]
    ex = executor(items)
    now = 0.0
    while not ex.finished:
        now += 0.5
        ex.step(now, at(0.2))
    assert ex.drain_reached() == [0, 1, 0, 1, 0, 1, 3]  # jumps are not reported reached
    assert now == pytest.approx(7.0)


def test_jump_for_ever_keeps_looping() -> None:
    items = [delay(0, 2.0), item(1, MissionCommand.DO_JUMP, p1=0.0, p2=-1.0), delay(2, 1.0)]
    ex = executor(items)
    for tick in range(1, 201):
        ex.step(tick * 0.5, at(0.2))
    assert not ex.finished
    assert ex.drain_reached() == [0] * 50


def test_a_loop_of_instant_items_waits_for_the_next_step() -> None:
    items = [item(0, MissionCommand.DO_CHANGE_SPEED, p1=0.0, p2=0.03, p3=-1.0),
             item(1, MissionCommand.DO_JUMP, p1=0.0, p2=-1.0)]
    ex = executor(items)
    targets = ex.step(1.0, at(0.2))
    assert targets.depth_m == 0.2
    assert len(ex.drain_reached()) == 3  # 2 * 2 + 2 instant completions, half of them jumps


def test_jump_to_abandons_the_item_and_can_refill_jump_counters() -> None:
    items = [delay(0, 1.0), item(1, MissionCommand.DO_JUMP, p1=0.0, p2=1.0), delay(2, 10.0),
             delay(3, 1.0)]
    ex = executor(items)
    for now in (1.0, 2.0):
        ex.step(now, at(0.2))
    assert ex.current_seq == 2 and ex.drain_reached() == [0, 0]
    ex.jump_to(0, 5.0, at(0.2))
    ex.step(6.0, at(0.2))
    assert ex.current_seq == 2  # the jump's one repeat is spent
    ex.jump_to(0, 7.0, at(0.2), reset_jumps=True)
    ex.step(8.0, at(0.2))
    assert ex.current_seq == 0  # jumped back once more
    assert ex.drain_reached() == [0, 0]
    with pytest.raises(MissionError, match="no mission item 4"):
        ex.jump_to(4, 9.0, at(0.2))


def test_jump_to_out_of_a_climb_rate_leg_holds_where_it_had_gone() -> None:
    items = [item(0, MissionCommand.NAV_ATTITUDE_TIME, p1=100.0, x=50), delay(1, 5.0)]
    ex = executor(items, depth_m=1.0)
    ex.step(0.0, at(1.0))
    ex.jump_to(1, 4.0, at(0.9))
    assert ex.step(4.0, at(0.9)).depth_m == pytest.approx(0.8)  # 4 s climbing at 5 cm/s
    assert ex.drain_reached() == []


def test_jump_to_restarts_a_finished_mission() -> None:
    ex = executor([delay(0, 1.0), delay(1, 1.0)])
    for now in (1.0, 2.0):
        ex.step(now, at(0.2))
    assert ex.finished
    ex.jump_to(1, 3.0, at(0.2))
    assert not ex.finished and ex.end_action is None
    ex.step(4.0, at(0.2))
    assert ex.finished and ex.drain_reached() == [0, 1, 1]


# ----------------------------------------------------------------- pause, resume, end


def test_pause_holds_depth_level_and_stops_the_clock() -> None:
    items = [item(0, MissionCommand.NAV_LOITER_TIME, p1=10.0, depth_m=0.4),
             item(1, MissionCommand.NAV_ATTITUDE_TIME, p1=5.0, p3=10.0), delay(2, 1.0)]
    ex = executor(items, depth_m=0.4)
    ex.step(0.0, at(0.4))  # arrives at once
    ex.step(4.0, at(0.4))
    ex.pause(4.0, at(0.43, 0.05, 0.05))
    assert ex.paused
    for now in (5.0, 20.0, 23.9):
        assert ex.step(now, at(0.5)) == MissionTargets(0.43, 0.0, 0.0)
    assert ex.current_seq == 0 and ex.drain_reached() == []
    ex.resume(24.0)
    assert not ex.paused
    ex.step(29.9, at(0.4))
    assert ex.current_seq == 0  # 4 s before the pause + 5.9 s after
    ex.step(30.0, at(0.4))
    assert ex.current_seq == 1


def test_pause_during_an_attitude_leg_resumes_the_rest_of_it() -> None:
    items = [item(0, MissionCommand.NAV_ATTITUDE_TIME, p1=10.0, p3=10.0), delay(1, 1.0)]
    ex = executor(items)
    ex.step(3.0, at(0.2))
    ex.pause(3.0, at(0.2))
    ex.resume(13.0)
    targets = ex.step(19.9, at(0.2))
    np.testing.assert_allclose(targets.pitch_rad, 10.0 * DEG)
    ex.step(20.0, at(0.2))
    assert ex.current_seq == 1


def test_jump_to_while_paused_starts_at_resume() -> None:
    ex = executor([delay(0, 5.0), item(1, MissionCommand.NAV_LOITER_TIME, p1=2.0, depth_m=0.6)])
    ex.pause(1.0, at(0.2))
    ex.jump_to(1, 2.0, at(0.2))
    assert ex.step(3.0, at(0.2)) == MissionTargets(0.2, 0.0, 0.0)  # still paused
    ex.resume(4.0)
    assert ex.step(4.0, at(0.2)).depth_m == 0.6


@pytest.mark.parametrize("end_action", [EndAction.SURFACE, EndAction.HOLD_DEPTH])
def test_finished_mission_reports_its_end_action_and_never_changes_targets(
        end_action: EndAction) -> None:
    config = MissionConfig(end_action=end_action)
    items = [change_alt(0, 0.5), item(1, MissionCommand.NAV_ATTITUDE_TIME, p1=2.0, p2=5.0)]
    ex = executor(items, config)
    ex.step(1.0, at(0.5))
    assert ex.end_action is None
    final = ex.step(3.0, at(0.5))
    assert ex.finished and ex.end_action is end_action
    assert final == MissionTargets(0.5, 0.0, 0.0, None, 0.05)
    assert ex.current_seq == 1
    assert ex.drain_reached() == [0, 1]
    for now, measured in ((4.0, at(0.1, 0.3, 0.3, 2.0)), (1000.0, at(3.0))):
        assert ex.step(now, measured) == final
    ex.pause(1001.0, at(2.0))
    assert ex.step(1002.0, at(2.0)) == final
    assert ex.drain_reached() == []


def test_start_in_the_middle() -> None:
    ex = executor([change_alt(0, 0.5), delay(1, 3.0), change_alt(2, 0.3)], start_seq=1)
    targets = ex.step(0.0, at(0.25))
    assert ex.current_seq == 1 and targets.depth_m == 0.2  # the depth at the start is held


def test_yaw_item_turns_with_depth_held_and_ends_level() -> None:
    items = [item(0, MissionCommand.CONDITION_YAW, p1=90.0, p3=0.0, p4=0.0), delay(1, 1.0)]
    ex = MissionExecutor(items, CONFIG, start_seq=0, now=0.0, measured=at(0.4, yaw_rad=60.0 * DEG))
    targets = ex.step(0.0, at(0.4, yaw_rad=60.0 * DEG))  # +30 deg, shortest way
    assert targets.depth_m == 0.4
    np.testing.assert_allclose((targets.roll_rad, targets.pitch_rad), (0.0, 15.0 * DEG))


def test_sawtooth_of_climb_rate_legs_moves_the_reference_at_the_set_speed() -> None:
    items = [item(0, MissionCommand.DO_CHANGE_SPEED, p1=0.0, p2=0.03, p3=-1.0),
             change_alt(1, 0.2),
             item(2, MissionCommand.NAV_ATTITUDE_TIME, p1=20.0, p3=-15.0, x=-30),
             item(3, MissionCommand.NAV_ATTITUDE_TIME, p1=20.0, p3=15.0, x=30),
             item(4, MissionCommand.DO_JUMP, p1=2.0, p2=1.0)]
    ex = executor(items, depth_m=0.2)
    dt_s, reference, now = 0.02, 0.2, 0.0
    deepest, pitch_at_deepest = 0.0, 0.0
    while not ex.finished:
        targets = ex.step(now, at(reference))
        reference = shape_depth_reference(reference, targets, dt_s)
        if reference > deepest:
            deepest, pitch_at_deepest = reference, targets.pitch_rad
        now += dt_s
        assert now < 200.0
    np.testing.assert_allclose(now, 80.0, atol=0.1)  # two pairs of 20 s legs (+ a tick each)
    np.testing.assert_allclose(deepest, 0.2 + 0.03 * 20.0, atol=0.002)
    np.testing.assert_allclose(pitch_at_deepest, -15.0 * DEG)
    np.testing.assert_allclose(reference, 0.2, atol=0.002)
    assert ex.drain_reached() == [0, 1, 2, 3, 2, 3]


# ----------------------------------------------------------------- refusals


def test_refusals() -> None:
    with pytest.raises(MissionError, match="no mission to run"):
        executor([])
    with pytest.raises(MissionError, match="index 1 has seq 2"):
        executor([delay(0, 1.0), delay(2, 1.0)])
    with pytest.raises(MissionError, match="command 16 is not supported"):
        executor([MissionItem(0, 2, 16, 1, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0)])
    with pytest.raises(MissionError, match="no mission item 3"):
        executor([delay(0, 1.0)], start_seq=3)
    with pytest.raises(ValueError, match="depth acceptance"):
        MissionConfig(depth_acceptance_m=0.0)
    with pytest.raises(ValueError, match="roll amplitude 30 deg"):
        MissionConfig(yaw_roll_rad=30.0 * DEG)


# ----------------------------------------------------------------- reference shaping


def test_shape_depth_reference() -> None:
    towards = MissionTargets(0.58, 0.0, 0.0, None, 0.05)
    assert shape_depth_reference(0.17, towards, 0.02) == pytest.approx(0.171)
    assert shape_depth_reference(0.5799, towards, 0.02) == pytest.approx(0.58)
    up = MissionTargets(0.17, 0.0, 0.0, None, 0.05)
    assert shape_depth_reference(0.58, up, 1.0) == pytest.approx(0.53)
    assert shape_depth_reference(0.2, MissionTargets(0.58, 0.0, 0.0), 0.02) == 0.58
    leg = MissionTargets(None, 0.0, -0.26, 0.03)
    assert shape_depth_reference(0.4, leg, 0.5) == pytest.approx(0.415)
    climb = MissionTargets(None, 0.0, 0.26, -0.05)
    assert shape_depth_reference(0.01, climb, 1.0) == 0.0  # never above the surface


def test_paper_depth_hold_mission_round_a_first_order_vehicle() -> None:
    """0.17 m -> 0.58 m and back with 60 s holds: the reference moves at 5 cm/s and the fake
    vehicle follows it with a first-order lag of 4 s."""
    depths = (0.17, 0.58, 0.17)
    items: list[MissionItem] = []
    for depth in depths:
        items.append(change_alt(len(items), depth))
        items.append(item(len(items), MissionCommand.NAV_LOITER_TIME, p1=60.0, depth_m=depth))
    ex = MissionExecutor(items, CONFIG, start_seq=0, now=0.0, measured=at(0.17))
    dt_s, tau_s = 0.02, 4.0
    reference, depth, now = 0.17, 0.17, 0.0
    reached_at: dict[int, float] = {}
    while not ex.finished:
        targets = ex.step(now, at(depth))
        reference = shape_depth_reference(reference, targets, dt_s)
        depth += (reference - depth) * dt_s / tau_s
        for seq in ex.drain_reached():
            reached_at[seq] = now
        now += dt_s
        assert now < 600.0
    assert sorted(reached_at) == [0, 1, 2, 3, 4, 5]
    # a ramp of 0.41 m at 0.05 m/s (8.2 s) followed with lag tau trails it by 0.2 m; the band
    # (3 cm) is reached about tau * ln(0.2 / 0.03) = 7.6 s after the ramp ends
    ramp_s = 0.41 / 0.05
    np.testing.assert_allclose(reached_at[0], 0.0, atol=0.05)
    np.testing.assert_allclose(reached_at[2] - reached_at[1], ramp_s + 4.0 * math.log(
        0.05 * 4.0 * (1.0 - math.exp(-ramp_s / 4.0)) / 0.03), atol=0.2)
    np.testing.assert_allclose(reached_at[3] - reached_at[2], 60.0, atol=0.05)
    assert ex.end_action is EndAction.SURFACE
