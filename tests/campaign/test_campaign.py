"""Campaigns end to end: a small campaign through the process pool and a Dask LocalCluster
gives the same rows, a failing or slow run is a failed row and the campaign goes on, Ctrl-C
keeps the rows written, `report` prints the table and draws the figures, a scenario's parameters
(and --param's) are flown and recorded, and `table` sets controllers side by side."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from sitl.__main__ import build_parser as sitl_parser
from sitl.campaign.__main__ import main
from sitl.campaign.execute import Executor, Row, draw, execute, jobs, run_one
from sitl.campaign.metrics import BoundMove
from sitl.campaign.scenario import load_scenario

SMALL = """title = "small"
seed = 11
duration_s = 3
timeout_s = 300
mode = "ALT_HOLD"
target_depth_m = 0.3

[perturb]
mass = { normal = [0.0, 1.0] }
cob_x_mm = { uniform = [-2.0, 2.0] }
drag = 10
"""


def _scenario(tmp_path: Path, text: str = SMALL) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _rows(path: Path) -> list[Row]:
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]
    return sorted(rows, key=lambda row: row["run"])


def test_seeds_come_from_the_spawned_sequence_and_draws_repeat(tmp_path: Path) -> None:
    scenario = load_scenario(_scenario(tmp_path))
    runs = jobs(scenario, 4)
    assert [(job.entropy, job.spawn_key) for job in runs] == [(11, (i,)) for i in range(4)]
    assert draw(runs[2]) == draw(jobs(scenario, 3)[2])  # a run does not depend on N
    seeds = {draw(job)[0] for job in runs}
    assert len(seeds) == 4


def test_the_pool_and_a_dask_local_cluster_give_the_same_rows(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _scenario(tmp_path)
    pool, dask = tmp_path / "pool.jsonl", tmp_path / "dask.jsonl"
    assert main([str(scenario), "-n", "3", "-o", str(pool), "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "runs: 3 of 3 recorded, 3 finished, 0 failed" in out
    assert "runs/s on a process pool, 2 workers" in out
    assert main([str(scenario), "-n", "3", "-o", str(dask), "--dask-local",
                 "--workers", "1"]) == 0
    assert "Dask LocalCluster, 1 workers" in capsys.readouterr().out
    rows = _rows(pool)
    assert rows == _rows(dask)  # whichever executor, whatever the finishing order
    assert main(["compare", str(pool), str(dask)]) == 0
    assert "3 rows, the same in both files" in capsys.readouterr().out
    assert [row["run"] for row in rows] == [0, 1, 2]
    for row in rows:
        assert row["status"] == "ok"
        assert row["seed"]["entropy"] == 11 and row["seed"]["spawn_key"] == [row["run"]]
        assert set(row["perturbation"]) == {"mass", "cob_x_mm", "drag"}
        assert row["metrics"]["piston_travel_mm"] > 0.0
        assert f"--seed {row['seed']['plant_seed']} " in row["replay"]
        assert "--perturb mass=" in row["replay"]


def test_compare_names_the_runs_that_differ_whatever_their_order(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first, second = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    rows = [{"run": run, "status": "ok", "metrics": {"rms": 0.01 * run}} for run in range(3)]
    first.write_text("".join(json.dumps(row) + "\n" for row in rows), encoding="utf-8")
    changed = [rows[2], {**rows[1], "metrics": {"rms": 0.5}}]  # run 0 missing, run 1 differs
    second.write_text("".join(json.dumps(row) + "\n" for row in changed), encoding="utf-8")
    assert main(["compare", str(first), str(second)]) == 1
    out = capsys.readouterr().out
    assert "run 0: only in the first" in out
    assert "run 1: differs in metrics" in out
    assert "run 2" not in out
    assert "2 of 3 runs differ" in out
    second.write_text("".join(json.dumps(row) + "\n" for row in reversed(rows)),
                      encoding="utf-8")
    assert main(["compare", str(first), str(second)]) == 0
    assert main(["compare", str(first), str(tmp_path / "missing.jsonl")]) == 2


def test_a_run_that_raises_or_times_out_is_a_failed_row_and_the_rest_go_on(
        tmp_path: Path) -> None:
    # mass ~ N(-150, 1) % is no plant at all: every draw is refused inside the run.
    bad = load_scenario(_scenario(tmp_path, SMALL.replace("[0.0, 1.0]", "[-150.0, 1.0]")))
    row = run_one(jobs(bad, 1)[0])
    assert row["status"] == "failed" and "PerturbError" in row["error"]
    assert row["seed"]["spawn_key"] == [0] and "plant_seed" in row["seed"]
    slow = load_scenario(_scenario(tmp_path, SMALL.replace("timeout_s = 300",
                                                           "timeout_s = 0.000001")))
    row = run_one(jobs(slow, 1)[0])
    assert row["status"] == "failed" and "RunTimeout" in row["error"]
    mixed = [*jobs(bad, 1), *jobs(slow, 2)]
    rows: list[Row] = []
    execute(mixed, Executor(workers=1), rows.append)
    assert len(rows) == 3 and all(r["status"] == "failed" for r in rows)


def test_ctrl_c_stops_the_workers_and_keeps_what_was_written(tmp_path: Path) -> None:
    scenario = load_scenario(_scenario(tmp_path, SMALL.replace("timeout_s = 300",
                                                               "timeout_s = 0.000001")))
    seen: list[Row] = []

    def interrupt(row: Row) -> None:
        seen.append(row)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute(jobs(scenario, 6), Executor(workers=1), interrupt)
    assert len(seen) == 1


def test_report_prints_the_table_and_draws_the_figures(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    results = tmp_path / "r.jsonl"
    rows = [{"run": run, "status": "ok", "perturbation": {"mass": mass, "drag": 10.0},
             "replay": f"reefglider-sitl --in-process --seed {run}",
             "metrics": {"settling_time_s": 30.0 + run, "rms_depth_error_m": 0.01 * mass,
                         "piston_travel_mm": 50.0, "failsafes": [], "failsafe_events": 0}}
            for run, mass in ((0, 1.0), (1, 2.0), (2, 0.5))]
    rows.append({"run": 3, "status": "failed", "seed": {"entropy": 1, "spawn_key": [3]},
                 "error": "Traceback ...\nValueError: broken"})
    results.write_text("".join(json.dumps(row) + "\n" for row in rows) + "not json\n",
                       encoding="utf-8")
    assert main(["report", str(results)]) == 0
    captured = capsys.readouterr()
    assert "runs: 4 recorded, 3 finished, 1 failed" in captured.out
    assert "rms_depth_error_m (m)" in captured.out and "p50" in captured.out
    assert "worst rms_depth_error_m:\n  run 1: 0.02: reefglider-sitl --in-process --seed 1" \
        in captured.out
    assert "failed run 3: ValueError: broken" in captured.out
    assert "r.jsonl:5: skipped, not a JSON row" in captured.err
    for name in ("r-histograms.png", "r-scatter.png"):
        png = tmp_path / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_a_scenario_s_params_are_flown_recorded_and_replayed(tmp_path: Path) -> None:
    text = SMALL.replace("duration_s = 3", "duration_s = 8") + "\n[params]\nCTRL_TYPE = 0\n"
    paper = load_scenario(_scenario(tmp_path, text))
    cascade = load_scenario(_scenario(tmp_path, text.replace("CTRL_TYPE = 0", "CTRL_TYPE = 2")))
    rows = [run_one(jobs(scenario, 1)[0]) for scenario in (paper, cascade)]
    assert [row["status"] for row in rows] == ["ok", "ok"], rows
    assert [row["params"] for row in rows] == [{"CTRL_TYPE": 0}, {"CTRL_TYPE": 2}]
    # The same plant (the same seed and draws), another controller: another flight.
    assert rows[0]["perturbation"] == rows[1]["perturbation"]
    assert rows[0]["metrics"]["piston_travel_mm"] != rows[1]["metrics"]["piston_travel_mm"]
    assert " --param CTRL_TYPE=2 " in rows[1]["replay"]
    args = sitl_parser().parse_args(shlex.split(rows[1]["replay"])[1:])
    assert args.param == [("CTRL_TYPE", 2)] and args.in_process


def test_param_overrides_the_scenario_for_every_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = SMALL.replace('target_depth_m = 0.3', 'target_depth_m = 0.3\n'
                         'depth_targets_at = [[2.5, 0.1]]') + "\n[params]\nCTRL_TYPE = 2\n"
    out = tmp_path / "r.jsonl"
    assert main([str(_scenario(tmp_path, text)), "-n", "2", "-o", str(out), "--workers", "1",
                 "--param", "CTRL_TYPE=0", "--param", "HOLD_DBAND=0.02"]) == 0
    assert "parameters: CTRL_TYPE=0, HOLD_DBAND=0.02" in capsys.readouterr().out
    for row in _rows(out):
        assert row["params"] == {"CTRL_TYPE": 0, "HOLD_DBAND": 0.02}
        assert "--param CTRL_TYPE=0 --param HOLD_DBAND=0.02" in row["replay"]
        assert "--target-depth-at 2.5:0.1" in row["replay"]
        assert row["metrics"]["move_overshoot_m"] is not None  # the later target, a move


def _table_row(run: int, ctrl: int, settling: float | None, status: str = "ok") -> Row:
    metrics = {"move_settling_s": settling, "move_bound_s": 10.0,
               "move_settling_ratio": None if settling is None else settling / 10.0,
               "move_overshoot_m": 0.01 * run, "move_max_tilt_deg": 0.5,
               "hold_rms_m": 0.002, "hold_moving_fraction": 0.25,
               "hold_travel_mm_per_min": 40.0}
    return {"run": run, "status": status, "params": {"CTRL_TYPE": ctrl},
            **({"metrics": metrics} if status == "ok" else {"error": "boom"})}


def test_table_puts_each_controller_s_percentiles_side_by_side(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "ctrl0.jsonl", tmp_path / "ctrl2.jsonl"
    a.write_text("".join(json.dumps(_table_row(run, 0, 20.0 + run)) + "\n"
                         for run in range(5)), encoding="utf-8")
    b_rows = [_table_row(run, 2, 11.0) for run in range(19)] + [_table_row(19, 2, None)]
    b.write_text("".join(json.dumps(row) + "\n" for row in b_rows), encoding="utf-8")
    assert main(["table", str(a), str(b)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("| figure | ctrl0 (CTRL_TYPE=0): p50 | ctrl0 (CTRL_TYPE=0): p95 | "
                        "ctrl2 (CTRL_TYPE=2): p50 | ctrl2 (CTRL_TYPE=2): p95 |")
    # p95 of 19 settled runs and one that never settled reaches into the unsettled one.
    assert "| settling | 22.0 s | 23.8 s | 11.0 s | unsettled |" in lines
    assert "| settling / bound | 2.20 x | 2.38 x | 1.10 x | unsettled |" in lines
    assert "| overshoot | 2.0 cm | 3.8 cm | 9.5 cm | 18.1 cm |" in lines
    assert "| depth RMS, hold | 2.0 mm | 2.0 mm | 2.0 mm | 2.0 mm |" in lines
    assert "| pistons moving, hold | 25 % | 25 % | 25 % | 25 % |" in lines
    assert lines[-1] == ("| runs | 5 finished, 0 failed, 0 unsettled |  | "
                         "20 finished, 0 failed, 1 unsettled |  |")
    a.write_text(a.read_text() + json.dumps(_table_row(5, 0, None, "failed")) + "\n")
    assert main(["table", str(a)]) == 1  # a failed run: the table is not the done one
    assert "| runs | 5 finished, 1 failed, 0 unsettled |  |" in capsys.readouterr().out


def test_bounds_from_an_earlier_campaign_are_reused_for_the_same_plant_and_move(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    computed: list[BoundMove] = []

    def bound(plant: object, problem: BoundMove) -> float:
        computed.append(problem)
        return 7.0

    monkeypatch.setattr("sitl.campaign.execute.move_bound_s", bound)
    text = SMALL + "\n[params]\nCTRL_TYPE = 0\n\n[metrics]\ndepth_band_m = 0.03\nbound = true\n"
    first = run_one(jobs(load_scenario(_scenario(tmp_path, text)), 1)[0])
    assert first["metrics"]["move_bound_s"] == 7.0 and len(computed) == 1
    assert first["bound_move"]["start_depth_m"] is None  # from floating at the surface
    assert first["bound_move"]["start_stroke_mm"] > 0.0
    assert first["metrics"]["move_settling_ratio"] is None  # 3 s: not settled
    other = load_scenario(_scenario(tmp_path, text.replace("CTRL_TYPE = 0", "CTRL_TYPE = 2")))
    marked = {**first, "metrics": {**first["metrics"], "move_bound_s": 99.0}}
    second = run_one(jobs(other, 1, {0: marked})[0])
    assert second["bound_move"] == first["bound_move"]  # the same plant, the same move
    assert second["metrics"]["move_bound_s"] == 99.0 and len(computed) == 1  # reused
    changed = {**marked, "perturbation": {**marked["perturbation"], "drag": 11.0}}
    third = run_one(jobs(other, 1, {0: changed})[0])
    assert third["metrics"]["move_bound_s"] == 7.0 and len(computed) == 2  # another plant
