"""`log export` and `plot` on the daemon's log.bin: every tick column back in TickRecord order,
a cut file read up to the cut, a file that is not a tick log refused by name."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.core.autopilot import TickRecord
from autopilot.core.state import Mode
from autopilot.runtime import dataflash
from autopilot.runtime.logs import BinLog
from gcs_scripts.__main__ import main
from gcs_scripts.binlog import read_binlog
from gcs_scripts.ticklog import TickLogError
from tests.closed_loop.harness import Loop


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TickRecord]]:
    """A run folder with the log.bin of 20 s in ALT_HOLD after 3 s disarmed."""
    loop = Loop()
    loop.run(3.0)
    loop.arm(Mode.ALT_HOLD)
    loop.run(20.0)
    folder = tmp_path_factory.mktemp("logs") / "20261212-072400"
    folder.mkdir()
    log = BinLog(folder / "log.bin",
                 dataflash.TickLayout(dataflash.record_columns(TickRecord)),
                 dataflash.Build((0, 1, 0), ""))
    log.open_with(loop.params.values(), lambda name: loop.params.spec(name).default)
    for record in loop.records:
        log.append_row(record.row())
    log.close()
    return folder, loop.records


def test_the_table_has_every_column_in_record_order(run: tuple[Path, list[TickRecord]]) -> None:
    folder, records = run
    log = read_binlog(folder / "log.bin")
    assert log.columns == TickRecord.columns()
    assert log.torn_bytes == 0
    assert len(log.data) == len(records)
    expected = np.array([r.row() for r in records], dtype=np.float64)
    np.testing.assert_allclose(log.column("t_s"), expected[:, 0], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(log.data[:, 1:], expected[:, 1:].astype(np.float32))


def test_log_export_writes_the_csv(run: tuple[Path, list[TickRecord]], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    folder, records = run
    out = tmp_path / "dive.csv"
    assert main(["log", "export", str(folder), "--csv", str(out)]) == 0
    assert f"wrote {len(records)} rows of {len(TickRecord.columns())} columns" \
        in capsys.readouterr().out
    with out.open() as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == TickRecord.columns()
    last = dict(zip(rows[0], rows[-1], strict=True))
    assert int(float(last["mode"])) == Mode.ALT_HOLD
    assert math.isclose(float(last["depth_m"]), records[-1].depth_m, rel_tol=1e-6)
    first = dict(zip(rows[0], rows[1], strict=True))
    assert first["target_depth_m"] == ""  # NaN (disarmed: no target) is an empty cell


def test_plot_draws_the_figure_from_the_run_folder(run: tuple[Path, list[TickRecord]],
                                                   tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    folder, _ = run
    out = tmp_path / "figure.png"
    assert main(["plot", str(folder), "-o", str(out), "--size", "640x480"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_cut_log_exports_up_to_the_cut(run: tuple[Path, list[TickRecord]], tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    folder, records = run
    data = (folder / "log.bin").read_bytes()
    cut = tmp_path / "log.bin"
    cut_at = len(data) - 5000
    while data[cut_at:cut_at + 2] == b"\xa3\x95":  # a cut inside a record, never between two
        cut_at -= 1
    cut.write_bytes(data[:cut_at])
    log = read_binlog(cut)
    assert 0 < log.torn_bytes < 200
    assert len(records) - 14 <= len(log.data) < len(records)
    assert main(["log", "export", str(cut), "--csv", str(tmp_path / "cut.csv")]) == 0
    assert "torn last record" in capsys.readouterr().err


def test_a_file_that_is_not_a_tick_log_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "log.bin"
    path.write_bytes(b"\xa3\x95\x80" + bytes(86))
    with pytest.raises(TickLogError, match="not a ReefGlider tick log"):
        read_binlog(path)
