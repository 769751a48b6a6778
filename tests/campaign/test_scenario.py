"""Scenario files: what they hold, and every bad input refused with the file and the line,
before anything runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from autopilot.core.state import Mode
from sitl.campaign.__main__ import main
from sitl.campaign.scenario import ScenarioError, load_scenario
from tests.sitl_runner.runner_process import ROOT

GOOD = """title = "t"
seed = 3
duration_s = 5
mode = "ALT_HOLD"
target_depth_m = 0.3

[perturb]
mass = { normal = [0.0, 1.0] }
drag = 10
cob_x_mm = { uniform = [-2, 2] }
volume = { triangular = [-1, 0, 1] }
piston_rate = { choice = [-10, 0, 10] }

[params]
CTRL_TYPE = 0
HOLD_DBAND = 0.02

[metrics]
depth_band_m = 0.04
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_scenario_holds_what_every_run_flies(tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, GOOD))
    assert scenario.mode is Mode.ALT_HOLD and scenario.target_depth_m == 0.3
    assert scenario.duration_s == 5.0 and scenario.seed == 3
    assert list(scenario.perturb) == ["mass", "volume", "cob_x_mm", "piston_rate", "drag"]
    assert scenario.bands.depth_m == 0.04
    assert scenario.params == {"CTRL_TYPE": 0, "HOLD_DBAND": 0.02}
    rng = np.random.default_rng(1)
    draws = {key: d.draw(rng) for key, d in scenario.perturb.items()}
    assert draws["drag"] == 10.0 and draws["piston_rate"] in (-10.0, 0.0, 10.0)
    assert -2.0 <= draws["cob_x_mm"] <= 2.0 and -1.0 <= draws["volume"] <= 1.0


def test_the_shipped_campaigns_load() -> None:
    names = sorted(path.name for path in (ROOT / "campaigns").glob("*.toml"))
    assert names == ["control_step_0_17_0_58.toml", "depth_hold.toml", "paper_depth_steps.toml",
                     "paper_pitch_sawtooth.toml", "paper_roll_sawtooth.toml", "paper_yaw.toml"]
    steps = load_scenario(ROOT / "campaigns" / "paper_depth_steps.toml")
    for name in names:
        scenario = load_scenario(ROOT / "campaigns" / name)
        assert scenario.perturb
        assert (scenario.mission is not None) == name.startswith("paper_")
        if name.startswith("control_"):  # the table's moves, over the paper's plants
            assert scenario.perturb == steps.perturb
            assert scenario.bands.depth_m == 0.03 and scenario.bands.bound
            assert not scenario.params  # the controller comes from --param
    step = load_scenario(ROOT / "campaigns" / "control_step_0_17_0_58.toml")
    assert step.target_depth_m == 0.17 and step.depth_targets_at == ((45.0, 0.58),)


@pytest.mark.parametrize(("change", "line", "message"), [
    (("seed = 3", "seed = 3\ncolour = 1"), 3, "unknown key 'colour'"),
    (("drag = 10", "drag = 10\nfoo_mm = 2"), 10, "unknown perturbation 'foo_mm'; the keys are: "),
    (("drag = 10", "drag = { normal = [1.0] }"), 9, "drag: normal needs its parameters "
                                                    r"\[mean, sd\]"),
    (("drag = 10", "drag = { normal = [] }"), 9, "drag: normal needs its parameters"),
    (("drag = 10", "drag = { gamma = [1, 2] }"), 9, "drag: unknown distribution 'gamma'"),
    (("drag = 10", "drag = { uniform = [2, 1] }"), 9, "drag: uniform needs low <= high"),
    (('mode = "ALT_HOLD"', 'mission = "nowhere.toml"'), 4, "mission file .*nowhere.toml does "
                                                          "not exist"),
    (('mode = "ALT_HOLD"', 'mode = "CRUISE"'), 4, "mode 'CRUISE' is not one of"),
    (("duration_s = 5", "duration_s = -5"), 3, "duration_s must be a positive number"),
    (("depth_band_m = 0.04", "depth_band = 0.04"), 19, "unknown metrics key 'depth_band'"),
    (("CTRL_TYPE = 0", "CTRL_TYPE = 0\nCTRL_TYP = 1"), 16, r"\[params\] no parameter "
                                                        r"'CTRL_TYP' \(did you mean CTRL_TYPE"),
    (("CTRL_TYPE = 0", "CTRL_TYPE = 3"), 15, r"\[params\] CTRL_TYPE: 3 outside 0..2"),
    (("CTRL_TYPE = 0", "CTRL_TYPE = 0.5"), 15, r"\[params\] CTRL_TYPE: 0.5 is not an integer"),
    (("HOLD_DBAND = 0.02", "HOLD_DBAND = 0.5"), 16, r"\[params\] HOLD_DBAND: 0.5 outside "
                                                    "0..0.2 m"),
    (("HOLD_DBAND = 0.02", 'HOLD_DBAND = "low"'), 16, "parameter HOLD_DBAND: a number"),
    (("target_depth_m = 0.3", "target_depth_m = 0.3\ndepth_targets_at = [[10, -1]]"), 6,
     "depth_targets_at is a list of"),
])
def test_bad_scenarios_are_refused_with_file_and_line(
        tmp_path: Path, change: tuple[str, str], line: int, message: str) -> None:
    path = _write(tmp_path, GOOD.replace(*change))
    with pytest.raises(ScenarioError, match=f"^{path}:{line}: {message}"):
        load_scenario(path)


def test_no_mission_and_no_mode_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, GOOD.replace('mode = "ALT_HOLD"\n', ""))
    with pytest.raises(ScenarioError, match="give a mission .* or a mode"):
        load_scenario(path)


def test_the_command_line_refuses_before_anything_starts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _write(tmp_path, GOOD.replace("drag = 10", "drag = { normal = [1.0] }"))
    out = tmp_path / "r.jsonl"
    assert main([str(scenario), "-n", "3", "-o", str(out)]) == 2
    assert f"{scenario}:9: drag: normal needs its parameters" in capsys.readouterr().err
    assert not out.exists()
    wrong = _write(tmp_path, GOOD.replace("HOLD_DBAND = 0.02", "HOLD_DBAND = 0.3"))
    assert main([str(wrong), "-n", "3", "-o", str(out)]) == 2
    assert f"{wrong}:16: [params] HOLD_DBAND: 0.3 outside 0..0.2 m" in capsys.readouterr().err
    assert not out.exists()
    good = _write(tmp_path, GOOD)
    for override, message in (("CTRL_TYPE=9", "CTRL_TYPE: 9 outside 0..2"),
                              ("NOPE=1", "no parameter 'NOPE'"),
                              ("CTRL_TYPE", "give NAME=VALUE")):
        with pytest.raises(SystemExit) as exit_info:
            main([str(good), "-n", "3", "-o", str(out), "--param", override])
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err
    assert not out.exists()
    for count in ("-3", "0", "two"):
        with pytest.raises(SystemExit) as exit_info:
            main([str(good), "-n", count, "-o", str(out)])
        assert exit_info.value.code == 2
        assert "the number of runs is a whole number >= 1" in capsys.readouterr().err
    assert not out.exists()
