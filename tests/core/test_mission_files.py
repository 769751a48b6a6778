"""The project's mission files (missions/*.waypoints) run to their end on the executor, round a
fake vehicle: depth follows the shaped reference with a first-order lag, roll and pitch follow
their targets, and yaw comes from the exact no-twist rotation composition."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from autopilot.core.mission import MissionExecutor
from autopilot.core.mission_types import Measured, MissionConfig, shape_depth_reference
from autopilot.core.state import MissionItem
from autopilot.core.yaw_manoeuvre import wrap_pi
from tests.core.test_mission_yaw import FakeVehicle

MISSIONS = pathlib.Path(__file__).resolve().parents[2] / "missions"
DEG = math.pi / 180.0


def read_wpl(path: pathlib.Path) -> list[MissionItem]:
    """QGC WPL 110 lines as MISSION_ITEM_INT would carry them (x, y unscaled: no positions)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("QGC WPL 110")
    items = []
    for line in lines[1:]:
        f = line.split("\t")
        items.append(MissionItem(int(f[0]), int(f[2]), int(f[3]), int(f[1]), int(f[11]),
                                 float(f[4]), float(f[5]), float(f[6]), float(f[7]),
                                 round(float(f[8])), round(float(f[9])), float(f[10])))
    return items


def fly(items: list[MissionItem], limit_s: float = 3600.0) -> dict[str, float]:
    config = MissionConfig()
    vehicle = FakeVehicle(yaw_rad=0.0, tau_s=2.0)
    depth, reference, now, dt_s, tau_depth_s = 0.0, 0.0, 0.0, 0.1, 4.0

    def measured() -> Measured:
        roll, pitch, yaw = vehicle.attitude()
        return Measured(depth, roll, pitch, yaw)

    ex = MissionExecutor(items, config, start_seq=0, now=0.0, measured=measured())
    reached: list[int] = []
    deepest = 0.0
    while not ex.finished:
        targets = ex.step(now, measured())
        reference = shape_depth_reference(reference, targets, dt_s)
        depth += (reference - depth) * dt_s / tau_depth_s
        vehicle.step(targets.roll_rad, targets.pitch_rad, dt_s)
        reached += ex.drain_reached()
        deepest = max(deepest, depth)
        now += dt_s
        assert now < limit_s, f"stuck at item {ex.current_seq}"
    _, _, yaw = vehicle.attitude()
    return {"time_s": now, "deepest_m": deepest, "yaw_rad": yaw, "final_depth_m": depth,
            "reached": float(len(reached))}


@pytest.mark.parametrize("name", ["depth_hold", "pitch_sawtooth", "roll_sawtooth", "yaw"])
def test_project_mission_files_run_to_the_end(name: str) -> None:
    items = read_wpl(MISSIONS / f"{name}.waypoints")
    assert not any(i.command == 177 for i in items)  # no jumps: each item reached once
    result = fly(items)
    assert result["reached"] == len(items)
    if name == "depth_hold":  # 0.17 m to 0.58 m and back in 10 cm steps, 60 s holds
        np.testing.assert_allclose(result["deepest_m"], 0.58, atol=0.005)
        np.testing.assert_allclose(result["final_depth_m"], 0.17, atol=0.03)
    if name.endswith("sawtooth"):  # 0.4 m to 1.4 m at 5 cm/s, four legs
        np.testing.assert_allclose(result["deepest_m"], 1.4, atol=0.01)
        np.testing.assert_allclose(result["final_depth_m"], 0.4, atol=0.03)
    if name == "yaw":  # CONDITION_YAW 90 deg clockwise, relative
        assert abs(wrap_pi(result["yaw_rad"] - 90.0 * DEG)) <= 5.0 * DEG
