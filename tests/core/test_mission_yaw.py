"""The yaw manoeuvre: its kinematics against exact rotation compositions, the planner, and turns
closed round a fake vehicle that rotates only about horizontal axes (or, perturbed, not quite).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.mission import MissionExecutor
from autopilot.core.mission_items import MissionCommand
from autopilot.core.mission_types import EndAction, Measured, MissionConfig
from autopilot.core.state import MissionItem
from autopilot.core.yaw_manoeuvre import (
    YawConfig,
    YawTurn,
    heading_change_rad,
    plan_manoeuvre,
    requested_turn_rad,
    wrap_pi,
)

DEG = math.pi / 180.0
DOWN = np.array([0.0, 0.0, 1.0])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation(vector_rad: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation by |v| about v (world frame)."""
    angle = float(np.linalg.norm(vector_rad))
    if angle == 0.0:
        return np.eye(3)
    k = vector_rad / angle
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    result: np.ndarray = np.eye(3) + math.sin(angle) * skew + (1.0 - math.cos(angle)) * skew @ skew
    return result


def euler(r: np.ndarray) -> tuple[float, float, float]:
    """ZYX roll, pitch, yaw of a NED-from-FRD rotation matrix."""
    return (math.atan2(r[2, 1], r[2, 2]), -math.asin(max(-1.0, min(1.0, r[2, 0]))),
            math.atan2(r[1, 0], r[0, 0]))


def rotate_towards(r: np.ndarray, d_roll: float, d_pitch: float, twist: float = 1.0
                   ) -> np.ndarray:
    """Compose one small rotation that changes Euler roll by d_roll and pitch by d_pitch as the
    vehicle's controllers would, about body x (roll) and the yawed pitch axis, with `twist` of
    the rotation's down component removed: 1 is the physics of horizontal moments only, 0 keeps
    the body-x roll as it is, and other values model a vehicle that twists when it rolls."""
    _, _, yaw = euler(r)
    omega = d_roll * r[:, 0] + d_pitch * (rot_z(yaw) @ np.array([0.0, 1.0, 0.0]))
    omega = omega - twist * float(omega @ DOWN) * DOWN
    result: np.ndarray = rotation(omega) @ r
    return result


class FakeVehicle:
    """Roll and pitch follow their targets with a first-order lag; the attitude is composed
    from small rotations (`rotate_towards`), and yaw is whatever that composition gives."""

    def __init__(self, yaw_rad: float = 0.0, tau_s: float = 2.0, twist: float = 1.0) -> None:
        self.r = rot_z(yaw_rad)
        self.tau_s = tau_s
        self.twist = twist

    def attitude(self) -> tuple[float, float, float]:
        return euler(self.r)

    def step(self, roll_target: float, pitch_target: float, dt_s: float) -> None:
        roll, pitch, _ = euler(self.r)
        alpha = dt_s / self.tau_s
        self.r = rotate_towards(self.r, alpha * (roll_target - roll),
                                alpha * (pitch_target - pitch), self.twist)


def fly_turn(turn: YawTurn, vehicle: FakeVehicle, dt_s: float = 0.1, limit_s: float = 3000.0,
             disturb: tuple[int, float] | None = None) -> float:
    """Step until the turn is done; returns the time taken (s). `disturb` = (manoeuvre number,
    yaw in rad) turns the vehicle by that much when that manoeuvre starts."""
    now = 0.0
    while not turn.done:
        if disturb is not None and turn.manoeuvres == disturb[0]:
            vehicle.r = rot_z(disturb[1]) @ vehicle.r
            disturb = None
        roll, pitch, yaw = vehicle.attitude()
        roll_t, pitch_t = turn.step(now, roll, pitch, yaw)
        vehicle.step(roll_t, pitch_t, dt_s)
        now += dt_s
        assert now < limit_s, "turn did not finish"
    return now


# ----------------------------------------------------------------- kinematics


@pytest.mark.parametrize(("pitch_deg", "roll_from_deg", "roll_to_deg"),
                         [(15.0, 0.0, 12.0), (15.0, 12.0, -12.0), (-20.0, -20.0, 20.0),
                          (60.0, 0.0, 40.0)])
def test_heading_change_matches_exact_no_twist_composition(
        pitch_deg: float, roll_from_deg: float, roll_to_deg: float) -> None:
    r = rot_y(pitch_deg * DEG) @ rot_x(roll_from_deg * DEG)
    steps = 4000
    for _ in range(steps):
        r = rotate_towards(r, (roll_to_deg - roll_from_deg) * DEG / steps, 0.0)
    roll, pitch, yaw = euler(r)
    expected = heading_change_rad(pitch_deg * DEG, roll_from_deg * DEG, roll_to_deg * DEG)
    np.testing.assert_allclose(yaw, expected, atol=1e-5)
    np.testing.assert_allclose((roll, pitch), (roll_to_deg * DEG, pitch_deg * DEG), atol=1e-3)


def test_pitch_roll_pitch_leaves_eq2_turn_and_pitching_adds_none() -> None:
    r = np.eye(3)
    for d_roll, d_pitch in ((0.0, 15.0), (12.0, 0.0), (0.0, -15.0), (-12.0, 0.0)):
        for _ in range(2000):
            r = rotate_towards(r, d_roll * DEG / 2000, d_pitch * DEG / 2000)
    roll, pitch, yaw = euler(r)
    np.testing.assert_allclose((roll, pitch), (0.0, 0.0), atol=1e-3)
    np.testing.assert_allclose(yaw, 12.0 * DEG * math.sin(15.0 * DEG), atol=1e-5)  # 3.106 deg


def test_body_axis_composition_turns_the_other_way() -> None:
    theta, phi = 15.0 * DEG, 12.0 * DEG
    roll, pitch, yaw = euler(rot_y(theta) @ rot_x(phi) @ rot_y(-theta))
    closed_form = math.atan2(-math.sin(theta) * math.sin(phi),
                             math.cos(phi) + (1.0 - math.cos(phi)) * math.cos(theta) ** 2)
    np.testing.assert_allclose(yaw, closed_form, atol=1e-12)
    np.testing.assert_allclose(yaw, -3.0847 * DEG, atol=1e-4 * DEG)
    assert heading_change_rad(theta, 0.0, phi) > 0.0 > yaw
    assert abs(pitch) > 0.3 * DEG  # and it does not end level


@pytest.mark.parametrize(("yaw_deg", "angle_deg", "direction", "relative", "turn_deg"), [
    (10.0, 90.0, 0, False, 80.0),
    (10.0, 350.0, 0, False, -20.0),
    (10.0, 350.0, 1, False, 340.0),
    (10.0, 90.0, -1, False, -280.0),
    (10.0, 30.0, 0, True, 30.0),
    (10.0, 30.0, 1, True, 30.0),
    (10.0, 30.0, -1, True, -30.0),
])
def test_requested_turn(yaw_deg: float, angle_deg: float, direction: int, relative: bool,
                        turn_deg: float) -> None:
    turn = requested_turn_rad(yaw_deg * DEG, angle_deg * DEG, direction, relative)
    np.testing.assert_allclose(turn, turn_deg * DEG, atol=1e-12)


def test_wrap_pi() -> None:
    np.testing.assert_allclose([wrap_pi(3.5 * math.pi), wrap_pi(-0.5), wrap_pi(2 * math.pi)],
                               [-0.5 * math.pi, -0.5, 0.0], atol=1e-12)


# ----------------------------------------------------------------- the planner


def test_plan_from_level_clips_the_roll_to_its_amplitude() -> None:
    plan = plan_manoeuvre(10.0 * DEG, 0.0, YawConfig())
    np.testing.assert_allclose((plan.pitch_rad, plan.roll_from_rad, plan.roll_to_rad),
                               (15.0 * DEG, 0.0, 12.0 * DEG))
    np.testing.assert_allclose(plan.predicted_rad, 12.0 * DEG * math.sin(15.0 * DEG))


def test_plan_swings_the_roll_back_through_level() -> None:
    plan = plan_manoeuvre(3.0 * DEG, 12.0 * DEG, YawConfig())
    assert plan.pitch_rad == pytest.approx(-15.0 * DEG)  # nose down so the roll can come back
    np.testing.assert_allclose(plan.roll_to_rad, 12.0 * DEG - 3.0 * DEG / math.sin(15.0 * DEG))
    np.testing.assert_allclose(plan.predicted_rad, 3.0 * DEG)


def test_plan_turning_left_from_a_right_roll() -> None:
    plan = plan_manoeuvre(-30.0 * DEG, 12.0 * DEG, YawConfig())
    assert plan.pitch_rad == pytest.approx(15.0 * DEG)
    assert plan.roll_to_rad == pytest.approx(-12.0 * DEG)
    np.testing.assert_allclose(plan.predicted_rad, -24.0 * DEG * math.sin(15.0 * DEG))


def test_plan_with_a_learned_gain_asks_for_more_roll() -> None:
    plan = plan_manoeuvre(1.5 * DEG, 0.0, YawConfig(), gain=0.5)
    np.testing.assert_allclose(plan.roll_to_rad, 3.0 * DEG / math.sin(15.0 * DEG))  # 11.6 deg
    np.testing.assert_allclose(plan.predicted_rad, 1.5 * DEG)


def test_config_refuses_amplitudes_beyond_20_deg() -> None:
    with pytest.raises(ValueError, match="pitch amplitude 25 deg"):
        YawConfig(pitch_rad=25.0 * DEG)
    with pytest.raises(ValueError, match="roll amplitude 0 deg"):
        YawConfig(roll_rad=0.0)


# ----------------------------------------------------------------- turns, closed


@pytest.mark.parametrize("turn_deg", [45.0, -60.0, 8.0])
def test_turn_converges_on_the_exact_kinematics(turn_deg: float) -> None:
    config = YawConfig()
    vehicle = FakeVehicle(yaw_rad=20.0 * DEG)
    turn = YawTurn(turn_deg * DEG, config, now=0.0, yaw_rad=20.0 * DEG)
    fly_turn(turn, vehicle)
    roll, pitch, yaw = vehicle.attitude()
    assert abs(wrap_pi(yaw - (20.0 + turn_deg) * DEG)) <= config.acceptance_rad
    assert abs(roll) <= config.attitude_acceptance_rad
    assert abs(pitch) <= config.attitude_acceptance_rad
    assert not turn.gave_up
    # first manoeuvre turns half a swing, later ones a full 6.2 deg swing at most
    swing_deg = 24.0 * math.sin(15.0 * DEG)
    fewest = math.ceil((abs(turn_deg) - 5.0 - swing_deg / 2) / swing_deg) + 1
    assert fewest <= turn.manoeuvres <= fewest + 2
    np.testing.assert_allclose(turn.gain, 1.0, atol=0.15)


def test_turn_phases_hold_their_targets() -> None:
    config = YawConfig()
    turn = YawTurn(10.0 * DEG, config, now=0.0, yaw_rad=0.0)
    assert turn.step(0.0, 0.0, 0.0, 0.0) == pytest.approx((0.0, 15.0 * DEG))
    assert turn.phase.name == "PITCH"
    assert turn.step(1.0, 0.0, 14.0 * DEG, 0.0) == pytest.approx((0.0, 15.0 * DEG))
    assert turn.step(3.9, 0.0, 14.0 * DEG, 0.0) == pytest.approx((0.0, 15.0 * DEG))
    # settled for settle_s = 3 s within 3 deg: on to the roll at that pitch
    assert turn.step(4.0, 0.0, 14.0 * DEG, 0.0) == pytest.approx((12.0 * DEG, 15.0 * DEG))
    assert turn.phase.name == "ROLL"
    turn.step(5.0, 11.0 * DEG, 15.0 * DEG, 3.0 * DEG)
    assert turn.step(8.0, 11.0 * DEG, 15.0 * DEG, 3.0 * DEG) == pytest.approx((12.0 * DEG, 0.0))
    assert turn.phase.name == "PITCH_BACK"
    # a phase that never settles ends at the timeout
    assert turn.step(67.9, 12.0 * DEG, 10.0 * DEG, 3.1 * DEG) == pytest.approx((12.0 * DEG, 0.0))
    roll_t, pitch_t = turn.step(68.0, 12.0 * DEG, 10.0 * DEG, 3.1 * DEG)
    assert turn.manoeuvres == 2
    np.testing.assert_allclose(turn.remaining_rad, 6.9 * DEG)
    np.testing.assert_allclose((roll_t, pitch_t), (12.0 * DEG, -15.0 * DEG))


def test_turn_learns_a_vehicle_that_turns_half_as_much() -> None:
    config = YawConfig()
    vehicle = FakeVehicle(twist=0.5)  # half the down component removed: half the turn
    turn = YawTurn(30.0 * DEG, config, now=0.0, yaw_rad=0.0)
    fly_turn(turn, vehicle)
    _, _, yaw = vehicle.attitude()
    assert abs(wrap_pi(yaw - 30.0 * DEG)) <= config.acceptance_rad
    np.testing.assert_allclose(turn.gain, 0.5, atol=0.08)
    assert not turn.gave_up


def test_turn_learns_a_vehicle_that_turns_the_other_way() -> None:
    config = YawConfig()
    vehicle = FakeVehicle(twist=-1.0)  # twists against eq. (2): the turn reverses
    turn = YawTurn(-25.0 * DEG, config, now=0.0, yaw_rad=0.0)
    fly_turn(turn, vehicle)
    _, _, yaw = vehicle.attitude()
    assert abs(wrap_pi(yaw + 25.0 * DEG)) <= config.acceptance_rad
    np.testing.assert_allclose(turn.gain, -1.0, atol=0.15)


def test_turn_replans_from_a_measured_heading_that_differs_from_the_prediction() -> None:
    config = YawConfig()
    vehicle = FakeVehicle()
    turn = YawTurn(20.0 * DEG, config, now=0.0, yaw_rad=0.0)
    # a current turns the vehicle 15 deg past the goal when manoeuvre 2 is planned: the turn
    # measured then is 3.1 + 15 deg, so what is left is about 1.9 deg ... once re-planned
    fly_turn(turn, vehicle, disturb=(2, 15.0 * DEG))
    _, _, yaw = vehicle.attitude()
    assert abs(wrap_pi(yaw - 20.0 * DEG)) <= config.acceptance_rad


def test_turn_gives_up_on_a_vehicle_that_does_not_turn() -> None:
    config = YawConfig()
    vehicle = FakeVehicle(twist=0.0)  # body-x roll and horizontal pitch: no net turn at all
    turn = YawTurn(12.0 * DEG, config, now=0.0, yaw_rad=0.0)
    fly_turn(turn, vehicle)
    roll, pitch, yaw = vehicle.attitude()
    assert turn.gave_up
    # the limit is 2 * ceil(12 / 6.2) + 4 = 8 manoeuvres
    assert turn.manoeuvres == 8
    assert abs(roll) <= config.attitude_acceptance_rad
    assert abs(pitch) <= config.attitude_acceptance_rad


def test_interrupted_turn_replans_from_level() -> None:
    config = YawConfig()
    vehicle = FakeVehicle()
    turn = YawTurn(15.0 * DEG, config, now=0.0, yaw_rad=0.0)
    now = 0.0
    while turn.manoeuvres < 2:
        roll, pitch, yaw = vehicle.attitude()
        vehicle.step(*turn.step(now, roll, pitch, yaw), dt_s=0.1)
        now += 0.1
    for _ in range(300):  # someone else levels the vehicle for 30 s
        vehicle.step(0.0, 0.0, 0.1)
        now += 0.1
    turn.interrupt(now)
    roll, pitch, yaw = vehicle.attitude()
    roll_t, pitch_t = turn.step(now, roll, pitch, yaw)
    assert turn.manoeuvres == 3
    np.testing.assert_allclose(roll_t, 0.0)  # starts again from level
    np.testing.assert_allclose(turn.remaining_rad, 15.0 * DEG - yaw, atol=1e-9)
    assert abs(pitch_t) == pytest.approx(15.0 * DEG)


def test_yaw_mission_reaches_its_heading_round_the_exact_kinematics() -> None:
    """The paper's yaw experiment as a mission: hold, turn to 100 deg true from 40 deg, hold."""
    def step_item(seq: int, command: MissionCommand, p1: float, p3: float = 0.0,
                  p4: float = 0.0) -> MissionItem:
        return MissionItem(seq, 2, int(command), int(seq == 0), 1, p1, 0.0, p3, p4, 0, 0, 0.0)

    items = [step_item(0, MissionCommand.CONDITION_DELAY, 10.0),
             step_item(1, MissionCommand.CONDITION_YAW, 100.0, p3=0.0, p4=0.0),
             step_item(2, MissionCommand.CONDITION_DELAY, 10.0)]
    vehicle = FakeVehicle(yaw_rad=40.0 * DEG)
    config = MissionConfig(end_action=EndAction.HOLD_DEPTH)

    def measured() -> Measured:
        roll, pitch, yaw = vehicle.attitude()
        return Measured(0.4, roll, pitch, yaw)

    ex = MissionExecutor(items, config, start_seq=0, now=0.0, measured=measured())
    now, dt_s, deepest_roll = 0.0, 0.1, 0.0
    while not ex.finished:
        targets = ex.step(now, measured())
        assert targets.depth_m == 0.4
        deepest_roll = max(deepest_roll, abs(targets.roll_rad), abs(targets.pitch_rad))
        vehicle.step(targets.roll_rad, targets.pitch_rad, dt_s)
        now += dt_s
        assert now < 2000.0
    roll, pitch, yaw = vehicle.attitude()
    assert abs(wrap_pi(yaw - 100.0 * DEG)) <= config.yaw_acceptance_rad  # the issue asks 15 deg
    assert abs(roll) < config.attitude_acceptance_rad and abs(pitch) < 3.0 * DEG
    np.testing.assert_allclose(deepest_roll, 15.0 * DEG)  # never beyond the amplitudes
    assert ex.drain_reached() == [0, 1, 2]
    assert ex.end_action is EndAction.HOLD_DEPTH


def test_heading_is_measured_only_once_it_is_still() -> None:
    turn = YawTurn(10.0 * DEG, YawConfig(), now=0.0, yaw_rad=0.0)
    turn.step(0.0, 0.0, 0.0, 0.0)
    turn.step(1.0, 0.0, 15.0 * DEG, 0.0)
    turn.step(4.0, 0.0, 15.0 * DEG, 0.0)  # on to the roll
    turn.step(5.0, 12.0 * DEG, 15.0 * DEG, 3.0 * DEG)
    turn.step(8.0, 12.0 * DEG, 15.0 * DEG, 3.0 * DEG)  # on to pitching back
    assert turn.phase.name == "PITCH_BACK"
    now, ended_at = 8.0, None
    while ended_at is None:
        now = round(now + 0.1, 1)
        yaw = (3.0 + 0.5 * min(max(now - 8.0, 0.0), 6.0)) * DEG  # drifts 0.5 deg/s to 6 deg
        turn.step(now, 12.0 * DEG, 0.0, yaw)
        if turn.phase.name != "PITCH_BACK":
            ended_at = now
        assert now < 100.0
    # the settle window restarts whenever the heading leaves 1 deg of where the window began:
    # at 8 s (3 deg), 10.1 s (4.05 deg) and 12.2 s (5.1 deg); still after that, it ends 3 s on
    # (not at 11 s, as a still heading would)
    assert 15.1 <= ended_at <= 15.4
    np.testing.assert_allclose(turn.remaining_rad, 4.0 * DEG)  # within 5 deg: levelling
    assert turn.phase.name == "LEVEL"


def test_a_turn_that_drifts_out_while_levelling_makes_another_manoeuvre() -> None:
    config = YawConfig()
    vehicle = FakeVehicle()
    turn = YawTurn(10.0 * DEG, config, now=0.0, yaw_rad=0.0)
    now, pushed, manoeuvres_when_levelling = 0.0, False, 0
    while not turn.done:
        roll, pitch, yaw = vehicle.attitude()
        roll_t, pitch_t = turn.step(now, roll, pitch, yaw)
        if turn.phase.name == "LEVEL" and not pushed:
            vehicle.r = rot_z(-8.0 * DEG) @ vehicle.r  # a current, while levelling
            pushed, manoeuvres_when_levelling = True, turn.manoeuvres
        vehicle.step(roll_t, pitch_t, 0.1)
        now += 0.1
        assert now < 2000.0
    _, _, yaw = vehicle.attitude()
    assert turn.manoeuvres > manoeuvres_when_levelling
    assert abs(wrap_pi(yaw - 10.0 * DEG)) <= config.acceptance_rad


def test_initial_gain_scales_the_first_manoeuvre() -> None:
    config = YawConfig(initial_gain=12.0)
    turn = YawTurn(10.0 * DEG, config, now=0.0, yaw_rad=0.0)
    roll_t, pitch_t = turn.step(0.0, 0.0, 0.0, 0.0)
    turn.step(3.0, 0.0, 15.0 * DEG, 0.0)
    roll_t, pitch_t = turn.step(6.0, 0.0, 15.0 * DEG, 0.0)
    np.testing.assert_allclose(roll_t, 10.0 * DEG / (12.0 * math.sin(15.0 * DEG)))  # 3.2 deg
    with pytest.raises(ValueError, match="yaw gain 0"):
        YawConfig(initial_gain=0.0)
