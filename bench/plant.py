"""The SITL plant's real-time factor for one vehicle (DESIGN.md section 8 asks >= 2000x).

Three scenarios, each stepped at the 20 ms tick with `Plant.step` alone (no sensors, no link):
    * submerged: the trimmed vehicle holding depth at 1.5 m (the common case),
    * sawtooth: pistons moving between a nose-down heavy and a nose-up light glide,
    * surface: floating, partly out of the water (the model's partial-submergence hydrostatics
      on every evaluation).
and the whole simulated MCU (plant + pistons + sensors + noise) submerged. The factor is
simulated time over wall time.

Usage:
    python bench/plant.py            # 3000 ticks (60 s of vehicle time) per scenario
    python bench/plant.py --smoke    # 150 ticks per scenario, a second or two; for the tests
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.link_contract import CommandFlags
from autopilot.model.allocation import trim_pinv
from autopilot.model.vehicle import load_vehicle
from sitl.dynamics import ACCELERATED
from sitl.plant import Plant, PlantConfig
from sitl.simulated_mcu import SimulatedMcu

TICK_S = 0.02


def plant_factor(plant: Plant, start_depth_m: float | None, ticks: int, sawtooth: bool,
                 trim_mm: tuple[float, ...]) -> float:
    """Simulated seconds per wall second of `Plant.step` over `ticks` ticks."""
    state = plant.initial_state(start_depth_m, trim_mm)
    down = (trim_mm[0] - 15.0, trim_mm[1] + 5.0, trim_mm[2] + 5.0, trim_mm[3] - 15.0)
    up = (trim_mm[0] + 15.0, trim_mm[1] - 5.0, trim_mm[2] - 5.0, trim_mm[3] + 15.0)
    started = time.perf_counter()
    for tick in range(ticks):
        targets = (down if (tick // 1500) % 2 == 0 else up) if sawtooth else trim_mm
        state = plant.step(state, targets, False, TICK_S)
    return ticks * TICK_S / (time.perf_counter() - started)


def mcu_factor(ticks: int, trim_mm: tuple[float, ...]) -> float:
    """Simulated seconds per wall second of the whole SimulatedMcu tick."""
    mcu = SimulatedMcu(load_vehicle(), PlantConfig(), seed=1, start_depth_m=1.5,
                       pistons_mm=trim_mm)
    started = time.perf_counter()
    for _ in range(ticks):
        mcu.sensor_frame()
        mcu.apply(trim_mm, CommandFlags.ARMED)
        mcu.advance()
    return ticks * TICK_S / (time.perf_counter() - started)


def main(argv: list[str] | None = None) -> int:
    """Run the scenarios and print their real-time factors."""
    parser = argparse.ArgumentParser(description="SITL plant real-time factor")
    parser.add_argument("--smoke", action="store_true", help="150 ticks per scenario")
    parser.add_argument("--ticks", type=int, default=3000, help="ticks per scenario")
    args = parser.parse_args(argv)
    ticks = 150 if args.smoke else args.ticks
    model = load_vehicle()
    started = time.perf_counter()
    plant = Plant(model, PlantConfig())
    trim_mm = tuple(float(s) for s in trim_pinv(model, plant.rho_kg_m3))
    plant.step(plant.initial_state(1.5, trim_mm), trim_mm, False, TICK_S)  # compile or load
    setup_s = time.perf_counter() - started
    mode = "numba-compiled" if ACCELERATED else "pure Python (no numba, or NUMBA_DISABLE_JIT=1)"
    print(f"plant real-time factor, one vehicle, {ticks} ticks of {TICK_S * 1000:.0f} ms each")
    print(f"  dynamics: {mode}; set-up and first step {setup_s:.2f} s")
    factors = {
        "submerged (hold 1.5 m)": plant_factor(plant, 1.5, ticks, False, trim_mm),
        "sawtooth (pistons moving)": plant_factor(plant, 1.5, ticks, True, trim_mm),
        "surface (floating)": plant_factor(plant, None, ticks, False, trim_mm),
        "simulated MCU (plant + sensors)": mcu_factor(ticks, trim_mm),
    }
    for name, factor in factors.items():
        print(f"  {name:34s} {factor:8.0f} x real time")
    print("  (DESIGN.md section 8 budget for the plant alone: >= 2000 x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
