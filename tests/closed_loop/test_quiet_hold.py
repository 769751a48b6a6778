"""The quiet hold closed loop: at the default settings, on the perturbed plant, the default
controller's hold meets issue 12's target (pistons moving in at most 2 % of the ticks, at most
5 mm/min of travel, depth within +-3 cm). bench/quiet_hold.py sweeps the settings."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from autopilot.core.autopilot import TickRecord
from autopilot.core.state import Mode
from sitl import perturb
from sitl.headless import GcsActions
from sitl.inprocess import InProcessRun
from sitl.plant import PlantState
from sitl.runner import RunnerConfig
from tests.closed_loop.harness import Loop

NEUTRAL_MM = 81.4
"""The perturbed plant's neutral stroke (docs/control.md)."""


def test_the_default_hold_is_quiet_on_the_perturbed_plant() -> None:
    # Booted at rest 0.6 m down (its depth zero), a little off neutral, asked to hold 5 cm
    # deeper: after the move and the settling, 90 s of hold.
    loop = Loop(start_depth_m=0.6, pistons_mm=(NEUTRAL_MM + 0.5,) * 4)
    loop.run(5.0)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=0.05).accepted
    loop.run(25.0)
    t0 = loop.truth[-1][0]
    loop.run(90.0)
    rows = loop.segment(t0, t0 + 91.0)
    moving = np.diff(rows[:, 4]) > 1e-9
    travel_mm_min = (rows[-1, 4] - rows[0, 4]) / 1.5
    error = rows[:, 1] - 0.05
    assert np.mean(moving) <= 0.02, f"pistons moving in {100 * np.mean(moving):.1f} % of ticks"
    assert travel_mm_min <= 5.0
    assert np.max(np.abs(error)) <= 0.03
    assert loop.autopilot.status().mode is Mode.ALT_HOLD


# Run 92 of campaigns/depth_hold.toml over 200 plants (docs/control.md, "Over 200 perturbed
# plants"): its --perturb values and seed, as the row's replay command gives them.
DRIFTING_PLANT = {
    "mass": 0.31433929661134186, "volume": -0.7442016713758914,
    "com_x_mm": -1.1468354120845308, "com_y_mm": 0.6581421339573972,
    "com_z_mm": 0.019203683016894506, "cob_x_mm": 1.1580570777713666,
    "cob_y_mm": -0.8434476619207537, "cob_z_mm": 0.6891284851580253,
    "piston_rate": -5.904049664877833, "offset_fl_mm": 0.24840188485604678,
    "offset_bl_mm": -0.19075802813142026, "offset_br_mm": 0.0614998024653716,
    "offset_fr_mm": -0.40247222519603815, "drag": -3.562247204994012,
    "added_mass": -4.876349467082726, "sensor_noise": 2.1225520587303537,
    "water_density_kg_m3": 995.4789852832282, "current_north_m_s": -0.0021299189766698628,
    "current_east_m_s": 0.005293757182078958,
}
DRIFTING_SEED = 3834017404245826671


def test_a_plant_that_drifted_to_the_bands_edge_stays_within_3_cm(tmp_path: Path) -> None:
    # That plant, flown as the campaign flies it (in process, lockstep): from floating, ALT_HOLD
    # to 0.5 m. The hold began at 26.5 s; with the policy before, a step from CTRL_TYPE 2's
    # estimate taken over went the wrong way, the next one came 10 s later and braked to stop
    # at 2.3 cm: the true depth was 3.1 cm deep at 48 s (3.2 cm at 50 s).
    plant = perturb.plant_config(DRIFTING_PLANT)
    config = RunnerConfig(
        speedup=None, seed=DRIFTING_SEED, duration_s=49.0, data_dir=tmp_path,
        water_density_kg_m3=plant.water_density_kg_m3, perturbation=plant.perturbation,
        current_ned_m_s=plant.current_ned_m_s,
        actions=GcsActions(arm=True, mode=Mode.ALT_HOLD, target_depth_m=0.5))
    rows: list[tuple[float, float, float]] = []

    def record(tick: TickRecord, state: PlantState) -> None:
        rows.append((float(tick.hovering), state.depth_m, tick.target_depth_m))

    result = InProcessRun(config, lambda line: None, tick_log=False, observer=record).run()
    assert result.status == 0
    table = np.array(rows)
    held = table[:, 0] > 0.0
    assert held.any() and held[-1], "the hold began and lasted to the end"
    first = int(np.argmax(held))
    error = table[first:, 1] - table[0, 1] - table[first:, 2]
    assert np.max(np.abs(error)) <= 0.03, f"{1000 * np.max(np.abs(error)):.1f} mm off"
