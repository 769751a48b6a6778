"""The headless ground station against a fake vehicle over real UDP: the order of its requests,
the mission upload protocol, ACKs and refusals, retried arming, and mission progress."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.state import Mode
from gcs_scripts.mission_files import Item
from sitl.gcs_client import GcsClient
from sitl.headless import ARM_RETRY_S, ActionRefused, Gate, GcsActions, fly
from tests.sitl_runner.fake_vehicle import VEHICLE_ID, FakeVehicle


def _item(seq: int, depth_m: float) -> Item:
    return Item(seq=seq, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                command=mavlink.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, current=int(seq == 0),
                autocontinue=1, param1=0.0, param2=0.0, param3=0.0, param4=0.0, x=0, y=0,
                z=-depth_m)


MISSION = (_item(0, 0.17), _item(1, 0.58), _item(2, 0.17))


class FakeClock:
    """Vehicle time that jumps to whatever is waited for."""

    def __init__(self) -> None:
        self.t_s = 0.0

    def wait_until(self, t_s: float) -> Awaitable[None]:
        self.t_s = max(self.t_s, t_s)
        future: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        future.set_result(None)
        return future


async def _connected(vehicle: FakeVehicle, texts: list[str]
                     ) -> tuple[GcsClient, tuple[str, int]]:
    loop = asyncio.get_running_loop()
    client = GcsClient(VEHICLE_ID, lambda severity, text: texts.append(text))
    port = await client.open()
    await loop.create_datagram_endpoint(lambda: vehicle, local_addr=("127.0.0.1", 0))
    address = ("127.0.0.1", port)
    vehicle.send(mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC, 0, 2, 3, 3), address)
    await asyncio.wait_for(client.heartbeat_seen.wait(), 5.0)
    return client, address


def test_mission_mode_targets_arm_start_in_order_with_retried_arming() -> None:
    async def scenario() -> tuple[FakeVehicle, list[str], list[str], FakeClock]:
        vehicle = FakeVehicle(refuse_arm=2)
        texts: list[str] = []
        client, _ = await _connected(vehicle, texts)
        gate = Gate()
        vehicle.gate = gate
        said: list[str] = []
        clock = FakeClock()
        actions = GcsActions(arm=True, mode=Mode.ALT_HOLD, target_depth_m=0.5,
                             mission=MISSION, mission_file=None)
        await fly(client, actions, clock, gate, said.append)
        await asyncio.sleep(0)  # the last datagram
        client.close()
        return vehicle, texts, said, clock

    vehicle, texts, said, clock = asyncio.run(scenario())
    assert vehicle.log == [
        "MISSION_COUNT 3", "MISSION_ACK",
        "MAV_CMD_DO_SET_MODE 1 2",
        "DEPTH 0.5",
        "MAV_CMD_COMPONENT_ARM_DISARM 1 0", "MAV_CMD_COMPONENT_ARM_DISARM 1 0",
        "MAV_CMD_COMPONENT_ARM_DISARM 1 0",
        "MAV_CMD_MISSION_START 0 0",
    ]
    assert [(m.seq, m.command, round(m.z, 2)) for m in vehicle.items] == [
        (0, mavlink.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, -0.17),
        (1, mavlink.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, -0.58),
        (2, mavlink.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, -0.17)]
    assert clock.t_s == 2.0  # two refusals, one second of vehicle time after each
    assert texts == ["PreArm: IMU calibration", "PreArm: IMU calibration"]
    assert "armed at t=2.00 s" in said
    # Every request that expects an answer reached the vehicle with the gate closed (so
    # lockstep held the plant back until the answer came).
    handled = vehicle.gate_closed_while_handling
    assert len(handled) == 1 + 3 + 1 + 1 + 3 + 1
    assert all(closed for kind, closed in handled if kind != "SET_POSITION_TARGET_GLOBAL_INT")


def test_a_refused_mode_ends_the_script_with_the_result_named() -> None:
    async def scenario() -> None:
        client, _ = await _connected(FakeVehicle(mode_result=mavlink.MAV_RESULT_DENIED), [])
        try:
            await fly(client, GcsActions(mode=Mode.GUIDED, arm=True), FakeClock(), Gate(),
                      lambda line: None)
        finally:
            client.close()

    with pytest.raises(ActionRefused, match="mode GUIDED refused: MAV_RESULT_DENIED"):
        asyncio.run(scenario())


def test_parameters_are_set_first_and_later_depth_targets_go_at_their_time() -> None:
    async def scenario() -> tuple[FakeVehicle, list[str], FakeClock]:
        vehicle = FakeVehicle()
        client, _ = await _connected(vehicle, [])
        gate = Gate()
        vehicle.gate = gate
        said: list[str] = []
        clock = FakeClock()
        actions = GcsActions(params=(("CTRL_TYPE", 0), ("HOLD_DBAND", 0.03)), arm=True,
                             mode=Mode.ALT_HOLD, target_depth_m=0.17,
                             depth_targets_at=((45.0, 0.58), (50.0, 0.3)))
        await fly(client, actions, clock, gate, said.append)
        await asyncio.sleep(0)
        client.close()
        return vehicle, said, clock

    vehicle, said, clock = asyncio.run(scenario())
    assert vehicle.log == ["PARAM_SET CTRL_TYPE 0", "PARAM_SET HOLD_DBAND 0.03",
                           "MAV_CMD_DO_SET_MODE 1 2", "DEPTH 0.17",
                           "MAV_CMD_COMPONENT_ARM_DISARM 1 0", "DEPTH 0.58", "DEPTH 0.3"]
    assert vehicle.params["CTRL_TYPE"] == 0.0
    # Held, as a command is; a later target until the vehicle has answered what came before.
    assert ("PARAM_SET", True) in vehicle.gate_closed_while_handling
    assert ("TIMESYNC", True) in vehicle.gate_closed_while_handling
    assert said[:2] == ["parameter CTRL_TYPE = 0 set", "parameter HOLD_DBAND = 0.03 set"]
    assert "depth target 0.58 m sent at t=45.00 s" in said and clock.t_s == 50.0


@pytest.mark.parametrize(("name", "value", "error"), [
    ("HOLD_DBAND", 5.0, "MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE"),
    ("NOPE", 0.0, "MAV_PARAM_ERROR_DOES_NOT_EXIST"),
])
def test_a_refused_parameter_ends_the_script_before_anything_else(
        name: str, value: float, error: str) -> None:
    vehicle = FakeVehicle()

    async def scenario() -> None:
        client, _ = await _connected(vehicle, [])
        try:
            await fly(client, GcsActions(params=((name, value),), arm=True), FakeClock(),
                      Gate(), lambda line: None)
        finally:
            client.close()

    with pytest.raises(ActionRefused, match=error):
        asyncio.run(scenario())
    assert vehicle.log == [f"PARAM_SET {name} {value:g}"]


def test_arming_refused_for_the_whole_retry_window_is_reported() -> None:
    async def scenario() -> None:
        client, _ = await _connected(FakeVehicle(refuse_arm=1000), [])
        try:
            await fly(client, GcsActions(arm=True), FakeClock(), Gate(), lambda line: None)
        finally:
            client.close()

    with pytest.raises(ActionRefused, match=f"arming refused for {ARM_RETRY_S:g} s"):
        asyncio.run(scenario())


def test_mission_progress_ends_at_the_last_item_reached_or_current_past_the_end() -> None:
    async def scenario() -> tuple[bool, list[int], tuple[list[int], bool]]:
        vehicle = FakeVehicle()
        texts: list[str] = []
        client, address = await _connected(vehicle, texts)
        await client.upload_mission(MISSION, 5.0)
        for seq in (0, 1):
            vehicle.send(mavlink.MAVLink_mission_item_reached_message(seq), address)
        vehicle.send(mavlink.MAVLink_mission_current_message(2), address)
        await _handled_up_to_a_marker(vehicle, address, texts)
        done_early = client.mission_done.is_set()
        vehicle.send(mavlink.MAVLink_mission_item_reached_message(2), address)
        await asyncio.wait_for(client.mission_done.wait(), 5.0)
        reached = list(client.items_reached)
        await client.upload_mission(MISSION, 5.0)  # a new mission starts a new count
        fresh = (list(client.items_reached), client.mission_done.is_set())
        vehicle.send(mavlink.MAVLink_mission_current_message(3), address)  # past the end
        await asyncio.wait_for(client.mission_done.wait(), 5.0)
        client.close()
        return done_early, reached, fresh

    done_early, reached, fresh = asyncio.run(scenario())
    assert not done_early, "item 2 current and items 0 and 1 reached is not the end"
    assert reached == [0, 1, 2]
    assert fresh == ([], False)


def test_a_vehicle_that_reports_its_mission_state_is_believed_over_the_last_item() -> None:
    """A mission ending in DO_JUMP repeat -1 has its last item reached at every round: the
    vehicle's MISSION_CURRENT.mission_state, when it sends one, says whether it is over."""
    def current(seq: int, state: int) -> mavlink.MAVLink_mission_current_message:
        return mavlink.MAVLink_mission_current_message(seq, len(MISSION), state)

    async def scenario() -> tuple[bool, bool]:
        vehicle = FakeVehicle()
        texts: list[str] = []
        client, address = await _connected(vehicle, texts)
        await client.upload_mission(MISSION, 5.0)
        vehicle.send(current(2, mavlink.MISSION_STATE_ACTIVE), address)
        vehicle.send(mavlink.MAVLink_mission_item_reached_message(2), address)
        vehicle.send(current(0, mavlink.MISSION_STATE_ACTIVE), address)  # jumped back
        await _handled_up_to_a_marker(vehicle, address, texts)
        looping = client.mission_done.is_set()
        texts.clear()
        vehicle.send(current(len(MISSION), mavlink.MISSION_STATE_COMPLETE), address)
        await _handled_up_to_a_marker(vehicle, address, texts)
        done = client.mission_done.is_set()
        client.close()
        return looping, done

    looping, done = asyncio.run(scenario())
    assert not looping, "the last item reached while the vehicle says ACTIVE is not the end"
    assert done


async def _handled_up_to_a_marker(vehicle: FakeVehicle, address: tuple[str, int],
                                  texts: list[str]) -> None:
    """Send a STATUSTEXT after what was sent, and return once the client has handled it (so
    everything before it, on the same socket, has been handled too)."""
    vehicle.send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, b"marker"),
                 address)
    for _ in range(500):
        if "marker" in texts:
            return
        await asyncio.sleep(0.01)
    raise TimeoutError("the client never handled the marker")
