"""qgc/ReefGliderActions.json: QGroundControl's MavlinkActions format, and every button works."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.core.state import MissionItem, Mode
from tests.protocol.fakes import FakeGcs, Harness

ACTIONS_FILE = Path(__file__).resolve().parents[2] / "qgc" / "ReefGliderActions.json"

# What QGroundControl's MavlinkActionManager::_loadActionsFile validates (key, JSON type).
REQUIRED = {"label": str, "description": str, "mavCmd": (int, float)}
OPTIONAL = {name: (int, float) for name in ("compId", *(f"param{i}" for i in range(1, 8)))}


def _actions() -> list[dict[str, Any]]:
    document = json.loads(ACTIONS_FILE.read_text(encoding="utf-8"))
    assert document["fileType"] == "MavlinkActions" and document["version"] == 1
    assert isinstance(document["actions"], list)
    return list(document["actions"])


def test_file_has_the_format_qgroundcontrol_loads() -> None:
    actions = _actions()
    assert [a["label"] for a in actions] == ["Start mission", "Surface", "Depth hold", "Disarm"]
    for action in actions:
        assert set(action) <= set(REQUIRED) | set(OPTIONAL), action
        for key, kind in REQUIRED.items():
            assert isinstance(action[key], kind), (action, key)
        for key, kind in OPTIONAL.items():
            if key in action:
                assert isinstance(action[key], kind), (action, key)


EXPECTED_CALLS = {
    "Start mission": ("start_mission", (0,)),
    "Surface": ("mode", (Mode.SURFACE,)),
    "Depth hold": ("mode", (Mode.ALT_HOLD,)),
    "Disarm": ("arm", (False, False)),
}


@pytest.mark.parametrize("action", _actions(), ids=lambda a: a["label"])
def test_each_button_is_accepted_by_the_vehicle(action: dict[str, Any]) -> None:
    gcs = FakeGcs("qgc", system_id=255, component_id=190)
    h = Harness(gcs)
    h.vehicle.mission = (MissionItem(0, 2, 112, 1, 1, 5.0, 0.0, 0.0, 0.0, 0, 0, 0.0),)
    params = [float(action.get(f"param{i}", 0.0)) for i in range(1, 8)]
    h.send(gcs, gcs.mav.command_long_encode(1, action.get("compId", 1), action["mavCmd"], 0,
                                            *params))
    ack = gcs.received("COMMAND_ACK")[0]
    assert (ack.command, ack.result) == (action["mavCmd"], apm.MAV_RESULT_ACCEPTED)
    assert h.vehicle.calls[-1] == EXPECTED_CALLS[action["label"]]
