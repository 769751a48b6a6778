"""A stored mission that cannot be used is moved aside and reported, never loaded.

Found by a probe: a mission.json holding an item whose x overflowed MISSION_ITEM_INT's int32
made every boot as silent as the one that stored it. A mission read from disk now gets the
same checks as an uploaded one (`check_mission`); one that fails is renamed
`mission.json.refused-<time>` and the reason queued as STATUSTEXT.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from autopilot.core.state import MissionItem, Severity
from autopilot.runtime.config import Config, SerialSpec
from autopilot.runtime.daemon import load_core
from autopilot.runtime.storage import DataStore, encode_mission

DELAY = 112
GOOD = MissionItem(0, 2, DELAY, 1, 1, 5.0, 0.0, 0.0, 0.0, 0, 0, 0.0)


def _config(tmp_path: Path) -> Config:
    return Config(serial=SerialSpec(str(tmp_path / "tty")), gcs=(),
                  data_dir=tmp_path / "data", log_dir=tmp_path / "logs")


def _write(tmp_path: Path, items: list[MissionItem]) -> bytes:
    (tmp_path / "data").mkdir(exist_ok=True)
    doc = json.loads(encode_mission(()))
    doc["items"] = [dataclasses.asdict(item) for item in items]
    data = json.dumps(doc).encode()
    (tmp_path / "data" / "mission.json").write_bytes(data)
    return data


@pytest.mark.parametrize(("items", "reason"), [
    ([dataclasses.replace(GOOD, x=3_000_000_000)], "item 0: x 3000000000 outside"),
    ([dataclasses.replace(GOOD, y=-(2**31) - 1)], "item 0: y -2147483649 outside"),
    ([GOOD, dataclasses.replace(GOOD, seq=1, command=21)], "command 21 is not supported"),
    ([dataclasses.replace(GOOD, seq=3)], "item 0: seq 3 out of order"),
    ([dataclasses.replace(GOOD, z=-1e300)], "z -1e+300 beyond float32"),
])
def test_refused_stored_mission_is_moved_aside_and_reported(
        tmp_path: Path, items: list[MissionItem], reason: str) -> None:
    data = _write(tmp_path, items)
    autopilot = load_core(_config(tmp_path).vehicle_file, DataStore(tmp_path / "data"))
    assert autopilot.mission_items() == ()
    texts = [(m.severity, m.text) for m in autopilot.drain_messages()]
    assert texts[-1] == (Severity.ERROR, "mission.json refused, moved aside: no mission")
    assert texts[-2][0] is Severity.WARNING and reason in texts[-2][1]
    assert not (tmp_path / "data" / "mission.json").exists()
    (aside,) = (tmp_path / "data").glob("mission.json.refused-*")
    assert aside.read_bytes() == data
    # The next boot starts clean: nothing left to refuse.
    again = load_core(_config(tmp_path).vehicle_file, DataStore(tmp_path / "data"))
    assert again.mission_items() == () and again.drain_messages() == []


def test_good_stored_mission_loads(tmp_path: Path) -> None:
    _write(tmp_path, [GOOD, dataclasses.replace(GOOD, seq=1, current=0)])
    autopilot = load_core(_config(tmp_path).vehicle_file, DataStore(tmp_path / "data"))
    assert len(autopilot.mission_items()) == 2 and autopilot.drain_messages() == []
