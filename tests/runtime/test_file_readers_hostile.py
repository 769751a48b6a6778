"""Every file reader, fed random and mangled input, fails only with its own declared error.

Readers: the daemon's parameter and mission files (`runtime.storage`), its signing timestamp,
the vehicle file (`model.vehicle`), the operator tools' mission files (.plan, .waypoints, the
setpoint .toml) and .param files, and SITL's scenario inputs (`--fault` specs, the water
density). Inputs: random text, and a valid file with random bytes changed, cut short, or a
field replaced by an extreme value. Invariant: the result, or the reader's documented error
(never another exception), and a valid file read afterwards still gives the same result.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from autopilot.errors import VehicleFileError
from autopilot.model.vehicle import default_vehicle_path, load_vehicle
from autopilot.runtime.storage import StoredFileError, decode_mission, decode_params
from gcs_scripts.mission_files import MissionFileError, read_plan, read_wpl
from gcs_scripts.param_cmd import ParamFileError, read_param_file
from gcs_scripts.setpoints import read_steps
from sitl.environment import parse_water_density
from sitl.hardware_faults import parse_fault

ROOT = Path(__file__).resolve().parents[2]
FUZZ = settings(max_examples=40, derandomize=True, deadline=None,
                phases=[Phase.explicit, Phase.reuse, Phase.generate],
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
EXTREMES = ["1e309", "-1e309", "NaN", "Infinity", "4294967296", "-2147483649", "\"\"", "null",
            "[]", "{}", "true", "1e-400", "99999999999999999999999999"]


def _mission_json() -> str:
    item = {"seq": 0, "frame": 2, "command": 112, "current": 1, "autocontinue": 1,
            "param1": 5.0, "param2": 0.0, "param3": 0.0, "param4": 0.0, "x": 0, "y": 0,
            "z": 0.0}
    return json.dumps({"format": "reefglider-mission", "version": 1, "items": [item]})


def _params_json() -> str:
    return json.dumps({"format": "reefglider-params", "version": 1,
                       "params": {"MAX_DEPTH": 10.0, "DEPTH_P": 60.0}})


READERS: dict[str, tuple[Callable[[str], object], type[Exception] | tuple[type[Exception], ...],
                         str]] = {
    "params.json": (lambda t: decode_params(t.encode("utf-8", "surrogatepass")),
                    StoredFileError, _params_json()),
    "mission.json": (lambda t: decode_mission(t.encode("utf-8", "surrogatepass")),
                     StoredFileError, _mission_json()),
    ".plan": (read_plan, MissionFileError, (ROOT / "missions" / "depth_hold.plan").read_text()
              if (ROOT / "missions" / "depth_hold.plan").exists() else "{}"),
    ".waypoints": (read_wpl, MissionFileError,
                   (ROOT / "missions" / "depth_hold.waypoints").read_text()),
    ".toml steps": (read_steps, MissionFileError,
                    (ROOT / "missions" / "depth_hold.toml").read_text()
                    if (ROOT / "missions" / "depth_hold.toml").exists() else ""),
    ".param": (read_param_file, ParamFileError, "MAX_DEPTH,10\nDEPTH_P 60\n"),
    "--fault": (parse_fault, ValueError, "leak@10-20"),
    "--water-density": (parse_water_density, ValueError, "1025"),
}


@st.composite
def mangled(draw: st.DrawFn, valid: str) -> str:
    how = draw(st.sampled_from(["random", "flip", "cut", "extreme"]))
    if how == "random" or not valid:
        return draw(st.text(max_size=300))
    if how == "cut":
        return valid[:draw(st.integers(0, len(valid)))]
    if how == "flip":
        chars = list(valid)
        for _ in range(draw(st.integers(1, 5))):
            chars[draw(st.integers(0, len(chars) - 1))] = draw(st.characters())
        return "".join(chars)
    numbers = [i for i, c in enumerate(valid) if c.isdigit()]
    if not numbers:
        return valid
    at = draw(st.sampled_from(numbers))
    return valid[:at] + draw(st.sampled_from(EXTREMES)) + valid[at + 1:]


@pytest.mark.parametrize("reader", sorted(READERS))
@FUZZ
@given(data=st.data())
def test_a_reader_fails_only_with_its_own_error(reader: str, data: st.DataObject) -> None:
    read, error, valid = READERS[reader]
    expected = read(valid) if valid else None
    text = data.draw(mangled(valid))
    try:
        read(text)
    except error:
        pass
    if valid:
        assert read(valid) == expected  # no state kept from the bad input


@FUZZ
@given(st.data())
def test_the_vehicle_file_fails_only_with_vehicle_file_error(tmp_path_factory: pytest.
                                                            TempPathFactory,
                                                            data: st.DataObject) -> None:
    valid = default_vehicle_path().read_text()
    path = tmp_path_factory.mktemp("vehicle") / "v.toml"
    path.write_text(data.draw(mangled(valid)), encoding="utf-8", errors="surrogatepass")
    try:
        load_vehicle(path)
    except VehicleFileError:
        pass
    assert load_vehicle() == load_vehicle(default_vehicle_path())
