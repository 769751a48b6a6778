"""`--perturb` and the scenario files' perturbation keys: parsing, refusals, exact replay, and
what each new term does to the plant (CoM and CoB offsets, piston rate and zeros, noise)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.link_contract import CommandFlags
from sitl import perturb
from sitl.__main__ import build_parser, config_from_args
from sitl.plant import Perturbation, Plant, PlantConfig
from sitl.simulated_mcu import SimulatedMcu
from tests.sim.plant_cases import MODEL, OPEN_WATER, TRIM_MM


def test_the_issues_example_parses_into_the_plant_config() -> None:
    values = perturb.parse("mass=5,volume=-1,cob_x_mm=3,drag=20")
    assert values == {"mass": 5.0, "volume": -1.0, "cob_x_mm": 3.0, "drag": 20.0}
    config = perturb.plant_config({**values, "water_density_kg_m3": 1020.0,
                                   "current_east_m_s": 0.1})
    assert config.perturbation == Perturbation(mass_pct=5.0, volume_pct=-1.0, cob_x_mm=3.0,
                                               drag_pct=20.0)
    assert config.water_density_kg_m3 == 1020.0
    assert config.current_ned_m_s == (0.0, 0.1, 0.0)
    assert perturb.values_of(config) == {"mass": 5.0, "volume": -1.0, "cob_x_mm": 3.0,
                                         "drag": 20.0, "water_density_kg_m3": 1020.0,
                                         "current_east_m_s": 0.1}


@pytest.mark.parametrize(("text", "message"), [
    ("mass=5,foo=2", "unknown perturbation 'foo'; the keys are: mass, volume, com_x_mm"),
    ("mass", "write KEY=VALUE"),
    ("mass=", "write KEY=VALUE"),
    ("mass=heavy", "'heavy' is not a number"),
    ("mass=1,mass=2", "mass given twice"),
    ("mass=-100", "percentage above -100"),
    ("drag=nan", "must be finite"),
    ("water_density_kg_m3=2000", "within 900..1100"),
])
def test_bad_perturbations_are_refused_with_the_reason(text: str, message: str) -> None:
    with pytest.raises(perturb.PerturbError, match=message):
        perturb.parse(text)


def test_every_key_names_a_field_or_the_environment() -> None:
    fields = {f for f in Perturbation.__dataclass_fields__}
    assert {k.field for k in perturb.KEYS if k.field is not None} == fields
    for key in perturb.KEYS:
        if key.field is not None:
            assert (key.unit == "%") == key.field.endswith("_pct")
            assert (key.unit == "mm") == key.name.endswith("_mm")


def test_the_written_form_reads_back_to_the_same_bits() -> None:
    values = {"mass": 0.1 + 0.2, "cob_x_mm": -1.0 / 3.0, "drag": 20.0, "volume": 1e-17}
    assert perturb.parse(perturb.format_values(values)) == values
    assert perturb.format_values({"drag": 20.0}) == "drag=20"


def test_the_command_line_takes_perturb_and_refuses_two_water_densities() -> None:
    parser = build_parser()
    config = config_from_args(parser.parse_args(
        ["--perturb", "mass=5,com_z_mm=-2,water_density_kg_m3=1020,current_north_m_s=0.05"]))
    assert config.perturbation == Perturbation(mass_pct=5.0, com_z_mm=-2.0)
    assert config.water_density_kg_m3 == 1020.0
    assert config.plant_config().current_ned_m_s == (0.05, 0.0, 0.0)
    with pytest.raises(ValueError, match="--water or --perturb"):
        config_from_args(parser.parse_args(["--water", "salt", "--perturb",
                                            "water_density_kg_m3=1000"]))


def _moment(config: PlantConfig) -> np.ndarray:
    plant = Plant(MODEL, config)
    return plant.restoring_at(plant.initial_state(1.0, TRIM_MM))


def test_moving_the_centres_turns_the_submerged_vehicle_the_way_physics_says() -> None:
    base = _moment(OPEN_WATER)
    plant = Plant(MODEL, OPEN_WATER)
    weight = plant.rigid_mass[0, 0] * 9.80665
    buoyancy = weight - base[2]  # level: the vertical force is W - B
    cob = _moment(PlantConfig(floor_depth_m=None, perturbation=Perturbation(cob_x_mm=3.0)))
    com = _moment(PlantConfig(floor_depth_m=None, perturbation=Perturbation(com_x_mm=3.0)))
    # Buoyancy ahead of the CoM lifts the nose (pitch up is +M in FRD); mass ahead lowers it.
    np.testing.assert_allclose(cob[4] - base[4], buoyancy * 0.003, rtol=1e-6)
    np.testing.assert_allclose(com[4] - base[4], -weight * 0.003, rtol=1e-6)
    np.testing.assert_allclose(cob[[0, 1, 2, 3, 5]], base[[0, 1, 2, 3, 5]], atol=1e-9)
    side = _moment(PlantConfig(floor_depth_m=None, perturbation=Perturbation(cob_y_mm=-2.0)))
    assert side[3] - base[3] == pytest.approx(buoyancy * 0.002, rel=1e-6)  # rolls to port


def test_a_piston_zero_offset_displaces_like_that_much_more_stroke() -> None:
    shifted = Plant(MODEL, PlantConfig(floor_depth_m=None,
                                       perturbation=Perturbation(offset_fl_mm=10.0)))
    plain = Plant(MODEL, OPEN_WATER)
    fl, bl, br, fr = TRIM_MM
    np.testing.assert_allclose(
        shifted.restoring_at(shifted.initial_state(1.0, TRIM_MM)),
        plain.restoring_at(plain.initial_state(1.0, (fl + 10.0, bl, br, fr))), atol=1e-9)


def test_piston_rate_scales_how_far_a_piston_runs_in_a_second() -> None:
    def travelled(rate_pct: float) -> float:
        plant = Plant(MODEL, PlantConfig(floor_depth_m=None,
                                         perturbation=Perturbation(piston_rate_pct=rate_pct)))
        state = plant.initial_state(None, (50.0, 50.0, 50.0, 50.0))
        for _ in range(50):
            state = plant.step(state, (10.0, 10.0, 10.0, 10.0), False, 0.02)
        return 50.0 - state.pistons[0].position_mm

    assert travelled(-50.0) == pytest.approx(travelled(0.0) / 2.0, rel=0.02)


def test_sensor_noise_scales_the_noise_not_the_stream() -> None:
    def pressures(noise_pct: float) -> np.ndarray:
        mcu = SimulatedMcu(MODEL, PlantConfig(perturbation=Perturbation(
            sensor_noise_pct=noise_pct)), seed=4, start_depth_m=1.0)
        values = []
        for _ in range(300):
            mcu.apply(TRIM_MM, CommandFlags.HOLD)
            mcu.advance()
            values.append(mcu.sensor_frame().pressure_pa)
        return np.asarray(values)

    quiet, loud = np.std(np.diff(pressures(0.0))), np.std(np.diff(pressures(900.0)))
    assert 6.0 < loud / quiet < 14.0  # ten times the noise (quantisation blurs it a little)
    assert math.isfinite(quiet) and quiet > 0.0
