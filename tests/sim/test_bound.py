"""The minimum-time bound of a rest-to-rest depth change (sitl.bound, reefglider-bound)."""

from __future__ import annotations

import math

import pytest

from autopilot.model.hydrostatics import restoring_wrench
from autopilot.model.vehicle import load_vehicle
from sitl.bound import HeaveModel, check_on_plant, minimum_time, settle_bound_s
from sitl.bound_cli import main
from sitl.plant import Plant, PlantConfig
from tests.closed_loop.harness import PAPER_STEP_BOUND_S, PERTURBED


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant(load_vehicle(), PlantConfig(floor_depth_m=None))


@pytest.fixture(scope="module")
def heave(plant: Plant) -> HeaveModel:
    return HeaveModel.from_plant(plant)


def test_heave_model_is_the_plants(plant: Plant, heave: HeaveModel) -> None:
    assert heave.mass_kg == pytest.approx(plant.mass_matrix[2, 2])
    plate = plant.coefficients.plate
    assert heave.quadratic_kg_m == pytest.approx(plate.half_area_rho * plate.cd_normal)
    for depth, stroke in ((0.12, 100.0), (0.2, 37.5), (0.3, 62.0), (1.0, 10.0)):
        exact = restoring_wrench(plant.model, [stroke] * 4, plant.rho_kg_m3, 0.0, 0.0, depth)[2]
        assert heave.force_n(depth, stroke) == pytest.approx(exact, abs=0.02)
    assert heave.neutral_stroke_mm() == pytest.approx(50.0, abs=0.5)
    assert heave.floating_depth_m(100.0) == pytest.approx(
        plant.initial_state(None, (100.0,) * 4).depth_m, abs=0.003)
    assert heave.speed_mm_s(0.5, extending=True) < heave.speed_mm_s(0.5, extending=False)


def test_paper_step_bound_is_bang_bang_and_flies_on_the_plant(
    plant: Plant, heave: HeaveModel
) -> None:
    zero = plant.initial_state(None, (100.0,) * 4).depth_m
    bound = minimum_time(heave, zero + 0.17, zero + 0.58)
    assert 8.0 < bound.time_s < 12.0
    assert [arc.target_mm for arc in bound.arcs] == [0.0, 100.0, pytest.approx(50.0, abs=0.5)]
    assert 0.0 < bound.switch_s[0] < bound.switch_s[1] < bound.time_s
    assert bound.residual[0] < 1e-4 and bound.residual[1] < 1e-4
    assert bound.grid_cheaper == 0
    assert settle_bound_s(bound) < bound.time_s
    # two switches at full piston speed: the stroke moves at 4.8 mm/s (in) between them
    rows = bound.trajectory.rows
    first = rows[(rows[:, 0] > 0.1) & (rows[:, 0] < bound.switch_s[0])]
    assert (first[-1, 3] - first[0, 3]) / (first[-1, 0] - first[0, 0]) == pytest.approx(-4.8)
    check = check_on_plant(plant, bound)
    assert abs(check.depth_error_m) < 0.01 and abs(check.speed_m_s) < 0.005
    assert check.settle_3cm_s == pytest.approx(settle_bound_s(bound), abs=0.3)


def test_impossible_moves_are_refused(heave: HeaveModel) -> None:
    with pytest.raises(ValueError, match="the goal is the start"):
        minimum_time(heave, 0.5, 0.5)
    heavy = HeaveModel(**{**{f: getattr(heave, f) for f in heave.__slots__},
                          "submerged_n": (15.0, heave.submerged_n[1])})
    with pytest.raises(ValueError, match="outside the stroke"):
        minimum_time(heavy, 0.3, 0.6)


def test_command_prints_the_bound_and_the_trajectory(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--from", "0.58", "--to", "0.17", "--no-check", "--every", "2"]) == 0
    out = capsys.readouterr().out
    assert "minimum time 0.580 m -> 0.170 m, rest to rest:" in out
    seconds = float(out.split("rest to rest: ")[1].split(" s")[0])
    assert 8.0 < seconds < 12.0 and math.isfinite(seconds)
    assert "t_s   depth_m    w_m_s  stroke_mm" in out


def test_command_refuses_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--from", "-1", "--to", "0.5"])
    assert "a depth is >= 0" in capsys.readouterr().err
    assert main(["--from", "0.2", "--to", "0.5", "--mass-pct", "20", "--no-check"]) == 2
    assert "outside the stroke" in capsys.readouterr().err


def test_the_closed_loop_tests_bound_is_the_perturbed_plants() -> None:
    plant = Plant(load_vehicle(), PlantConfig(perturbation=PERTURBED, floor_depth_m=None))
    zero = plant.initial_state(None, (100.0,) * 4).depth_m
    heave = HeaveModel.from_plant(plant)
    down = minimum_time(heave, zero + 0.17, zero + 0.58).time_s
    assert down == pytest.approx(PAPER_STEP_BOUND_S, abs=0.05)
