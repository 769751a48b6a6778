"""scripts/mcu_bench.py's calibration arithmetic, against the real board_config.hpp."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]


def _tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("mcu_bench", ROOT / "scripts" / "mcu_bench.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_flashed_calibration_is_read_from_board_config() -> None:
    tool = _tool()
    text = (ROOT / "firmware" / "core" / "board_config.hpp").read_text(encoding="utf-8")
    assert tool.flashed_calibration(text) == [(12, 1012)] * 4


def test_counts_come_back_from_the_reported_millimetres() -> None:
    tool = _tool()
    assert tool.counts_from_mm(0.0, (12, 1012)) == 12
    assert tool.counts_from_mm(100.0, (12, 1012)) == 1012
    assert tool.counts_from_mm(50.0, (1000, 100)) == 550


def test_the_new_calibration_line_pastes_into_board_config() -> None:
    tool = _tool()
    line = tool.calibration_lines([40.2, 960.0, math.nan, 30.0], [1001.0, 55.0, 800.0, 31.0])
    assert line == ("  PotCalibration pot[4] = {{true, 40, 1001}, {true, 960, 55}, "
                    "{false, 0, 1023}, {false, 0, 1023}};")
    text = (ROOT / "firmware" / "core" / "board_config.hpp").read_text(encoding="utf-8")
    assert tool.flashed_calibration(line) == [(40, 1001), (960, 55), (0, 1023), (0, 1023)]
    assert "PotCalibration pot[4] = {" in text
