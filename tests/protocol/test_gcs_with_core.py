"""The endpoint over the real core (`autopilot.core.autopilot.Autopilot`), not the fake.

The contract (`VehicleApi`) is the same; this checks the two sides agree on it: the
QGroundControl connect sequence with the core's real parameter registry, then arm, a mode
change seen in the heartbeat, and a refused parameter.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.state import MissionItem
from autopilot.protocol.gcs.wire_extras import MissionCurrentExt
from tests.core.fakes import Rig
from tests.protocol.fakes import FakeGcs, Harness, extra_fields
from tests.protocol.test_gcs_qgc_connect import run_connect


def test_qgc_connect_arm_mode_and_params_against_the_real_core() -> None:
    rig = Rig()
    rig.run(1.0)
    gcs = FakeGcs("qgc", system_id=255, component_id=190)
    h = Harness(gcs, vehicle=rig.autopilot)  # type: ignore[arg-type]
    found = run_connect(h, gcs)
    count = rig.autopilot.params.count()
    assert found["param_count"] == count and found["param_indices"] == set(range(count))
    assert found["elapsed_s"] < 3.0
    gcs.clear()
    h.send(gcs, gcs.mav.command_long_encode(1, 1, apm.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                            1, 0, 0, 0, 0, 0, 0))
    assert gcs.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
    h.send(gcs, gcs.mav.command_long_encode(1, 1, apm.MAV_CMD_DO_SET_MODE, 0,
                                            1, 2, 0, 0, 0, 0, 0))
    assert gcs.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
    rig.run(0.1)
    h.run_until(h.now + 1.0)
    beat = gcs.received("HEARTBEAT")[-1]
    assert beat.custom_mode == 2 and beat.base_mode & apm.MAV_MODE_FLAG_SAFETY_ARMED
    old = rig.autopilot.params.value("MAX_DEPTH")
    h.send(gcs, gcs.mav.param_set_encode(1, 1, b"MAX_DEPTH", float("nan"),
                                         apm.MAV_PARAM_TYPE_REAL32))
    assert gcs.received("PARAM_VALUE")[-1].param_value == old
    assert gcs.received("PARAM_ERROR")[-1].error == apm.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    assert gcs.received("GLOBAL_POSITION_INT")[-1].relative_alt == 0  # at the surface


def test_mission_paused_at_item_zero_reports_paused_from_the_real_core() -> None:
    """Found by a probe: paused at item 0, MISSION_CURRENT said NOT_STARTED."""
    rig = Rig()
    rig.run(1.0)
    gcs = FakeGcs("qgc", system_id=255, component_id=190)
    h = Harness(gcs, vehicle=rig.autopilot)  # type: ignore[arg-type]
    delay = MissionItem(0, apm.MAV_FRAME_MISSION, apm.MAV_CMD_CONDITION_DELAY, 1, 1, 60.0, 0.0,
                        0.0, 0.0, 0, 0, 0.0)
    assert rig.autopilot.replace_mission((delay,)).accepted
    for command, params in ((apm.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0)),
                            (apm.MAV_CMD_MISSION_START, (0, 0)),
                            (apm.MAV_CMD_DO_PAUSE_CONTINUE, (0, 0))):
        h.send(gcs, gcs.mav.command_long_encode(1, 1, command, 0, *params, 0, 0, 0, 0, 0))
        assert gcs.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
        rig.run(0.1)
    gcs.clear()
    h.run_until(h.now + 1.0)
    current = extra_fields(gcs.received("MISSION_CURRENT")[-1], MissionCurrentExt)
    assert (current["seq"], current["total"]) == (0, 1)
    assert current["mission_state"] == apm.MISSION_STATE_PAUSED
    assert current["mission_id"] != 0
