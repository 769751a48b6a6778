"""The per-tick DataFlash log: pymavlink's DFReader and mavlogdump.py read every column of a
closed-loop run back, with units, parameters, modes and texts; a cut file reads up to the cut."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import make_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader, mavutil

from autopilot.core.autopilot import TickRecord
from autopilot.core.params import ParamStore
from autopilot.core.state import Mode
from autopilot.runtime import dataflash
from autopilot.runtime.logs import BinLog
from tests.closed_loop.harness import Loop

BUILD = dataflash.Build((1, 2, 3), "1a2b3c4d")
UNIX_AT_FIRST_TICK_S = 1_797_058_800.25  # 2026-12-12 07:00:00.25 UTC


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TickRecord], ParamStore]:
    """A 12 s closed-loop run (3 s disarmed, then ALT_HOLD with a parameter change), logged."""
    loop = Loop()
    path = tmp_path_factory.mktemp("df") / "log.bin"
    log = _open(path, loop.params, unix_time=lambda: UNIX_AT_FIRST_TICK_S)
    loop.run(3.0)
    loop.arm(Mode.ALT_HOLD)
    loop.run(4.0)
    loop.params.set("DEPTH_P", 41.5)
    loop.run(5.0)
    for k, record in enumerate(loop.records):
        log.append_row(record.row())
        if k == 200:
            log.append_params(loop.params.values(), lambda n: loop.params.spec(n).default)
        if k == 300:
            log.append_text("Depth hold engaged at 0.00 m and a text longer than one MSG "
                            "record can carry, so it is split")
    log.close()
    assert (log.rows, log.rows_refused) == (len(loop.records), 0)
    return path, loop.records, loop.params


def _open(path: Path, params: ParamStore, record_type: type = TickRecord,
          unix_time: Callable[[], float] | None = None) -> BinLog:
    log = BinLog(path, dataflash.TickLayout(dataflash.record_columns(record_type)), BUILD,
                 unix_time)
    log.open_with(params.values(), lambda name: params.spec(name).default)
    return log


def _messages(path: Path) -> list[Any]:
    reader = DFReader.DFReader_binary(str(path))
    out = []
    while (message := reader.recv_msg()) is not None:
        out.append(message)
    return out


def _same(logged: float, value: float, fmt: str) -> bool:
    if fmt == "f":
        return bool(np.float32(value) == np.float32(logged)
                    or (math.isnan(value) and math.isnan(logged)))
    return logged == value


def test_every_column_of_every_tick_reads_back(run: tuple[Path, list[TickRecord], Any]) -> None:
    path, records, _ = run
    messages = _messages(path)
    where = {(m.Msg, m.Field): m.Column for m in messages if m.get_type() == "TCOL"}
    assert sorted(where.values()) == sorted(c for c in TickRecord.columns() if c != "t_s")
    layout = dataflash.TickLayout(dataflash.record_columns(TickRecord))
    by_type: dict[str, list[Any]] = {}
    for message in messages:
        by_type.setdefault(message.get_type(), []).append(message)
    for record_type in layout.tick_types:
        logged = by_type[record_type.name]
        assert len(logged) == len(records), record_type.name
        for message, record in zip(logged, records, strict=True):
            assert message.TimeUS == round(record.t_s * 1e6)
            for item in record_type.fields:
                value = getattr(record, where[(record_type.name, item.name)])
                assert _same(getattr(message, item.name), value, item.fmt), \
                    (record_type.name, item.name, value)


def test_units_modes_build_and_texts(run: tuple[Path, list[TickRecord], Any]) -> None:
    path, _, _ = run
    reader = DFReader.DFReader_binary(str(path))
    units = {(fmt.name, column): fmt.get_unit(column) for fmt in reader.formats.values()
             for column in fmt.columns if fmt.units is not None}
    assert units[("EST", "Depth")] == "m"
    assert units[("EST", "Roll")] == "rad"
    assert units[("SPOS", "FL")] == "mm"
    assert units[("SBAR", "Press")] == "Pa"
    assert units[("WREN", "WK")] == "N.m"
    assert units[("EST", "TimeUS")] == "µs"
    assert reader.mav_type == mavutil.mavlink.MAV_TYPE_SUBMARINE  # VER.BU = 7
    modes = [(m.Mode, m.ModeNum) for m in _messages(path) if m.get_type() == "MODE"]
    assert modes == [(Mode.MANUAL, Mode.MANUAL), (Mode.ALT_HOLD, Mode.ALT_HOLD)]
    assert [m.Id for m in _messages(path) if m.get_type() == "EV"] == [dataflash.EVENT_ARMED]
    texts = [m.Message for m in _messages(path) if m.get_type() == "MSG"]
    assert texts[0] == "ReefGlider V1.2.3 (1a2b3c4d)"
    assert "".join(texts[1:]) == ("Depth hold engaged at 0.00 m and a text longer than one MSG "
                                  "record can carry, so it is split")
    assert len(texts) == 3


def test_readers_show_the_computer_clock(run: tuple[Path, list[TickRecord], Any]) -> None:
    path, records, _ = run
    reader = DFReader.DFReader_binary(str(path))
    (gps,) = [m for m in _messages(path) if m.get_type() == "GPS"]
    assert (gps.Status, gps.TimeUS) == (0, round(records[0].t_s * 1e6))
    first = reader.recv_match(type="EST")
    assert first._timestamp == pytest.approx(UNIX_AT_FIRST_TICK_S, abs=1e-3)
    while (last := reader.recv_match(type="EST")) is not None:
        latest = last
    assert latest._timestamp - first._timestamp == pytest.approx(
        records[-1].t_s - records[0].t_s, abs=1e-6)


def test_parameters_at_start_and_on_change(run: tuple[Path, list[TickRecord], Any]) -> None:
    path, records, params = run
    parms = [m for m in _messages(path) if m.get_type() == "PARM"]
    at_start = {m.Name: m.Value for m in parms if m.TimeUS == 0}
    assert set(at_start) == set(params.values())
    assert at_start["DEPTH_P"] == params.spec("DEPTH_P").default
    (change,) = [m for m in parms if m.TimeUS != 0]
    assert (change.Name, change.Value) == ("DEPTH_P", 41.5)
    assert change.TimeUS == round(records[200].t_s * 1e6)
    assert change.Default == params.spec("DEPTH_P").default
    reader = DFReader.DFReader_binary(str(path))
    reader.rewind()
    while reader.recv_msg() is not None:
        pass
    assert reader.params["DEPTH_P"] == 41.5


def test_mavlogdump_lists_the_types_and_dumps_them(
        run: tuple[Path, list[TickRecord], Any]) -> None:
    path, records, _ = run
    shown = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--show-types",
                            str(path)], capture_output=True, text=True, check=True, timeout=60)
    types = set(shown.stdout.split())
    assert {"FMT", "FMTU", "UNIT", "MULT", "PARM", "MSG", "MODE", "VER", "TCOL", "GPS", "MCU",
            "EST", "TARG", "PIDD", "CMD", "STAT", "MISN", "FSAF"} <= types
    dumped = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--types",
                             "EST", str(path)], capture_output=True, text=True, check=True,
                            timeout=60)
    lines = [line for line in dumped.stdout.splitlines() if "EST {" in line]
    assert len(lines) == len(records)
    assert "Depth :" in lines[-1]


def test_a_cut_file_reads_every_record_before_the_cut(
        run: tuple[Path, list[TickRecord], Any], tmp_path: Path) -> None:
    path, records, _ = run
    data = path.read_bytes()
    layout = dataflash.TickLayout(dataflash.record_columns(TickRecord))
    cut = tmp_path / "cut.bin"
    cut.write_bytes(data[: len(data) - layout.tick_bytes * 100 - 37])  # mid-record
    ticks = [m.Tick for m in _messages(cut) if m.get_type() == "MCU"]
    assert ticks == [r.tick for r in records[: len(ticks)]]
    assert len(records) - 101 <= len(ticks) <= len(records) - 100


def test_a_new_column_lands_in_the_catch_all_group(tmp_path: Path) -> None:
    extra = [(f"pos_north_{k}_m", float) for k in range(20)] + [("fix_count", int)]
    record_type = make_dataclass("Wider", [*dataflash.record_columns(TickRecord), *extra],
                                 frozen=True)
    params = Loop().params
    log = _open(tmp_path / "log.bin", params, record_type)
    row = [0.5 if kind is float else 1 for _, kind in dataflash.record_columns(record_type)]
    row[-1] = 7
    log.append_row(row)
    log.close()
    messages = _messages(tmp_path / "log.bin")
    where = {m.Column: (m.Msg, m.Field) for m in messages if m.get_type() == "TCOL"}
    first, first_field = where["pos_north_0_m"]  # after any catch-all the real columns fill
    assert first.startswith("XTR") and first_field == "PosNorth0"
    spill, field = where["fix_count"]
    assert spill.startswith("XTR") and spill != first  # 21 columns overfill one record type
    (last,) = [m for m in messages if m.get_type() == spill]
    assert getattr(last, field) == 7
    reader = DFReader.DFReader_binary(str(tmp_path / "log.bin"))
    assert reader.formats[reader.name_to_id[first]].get_unit("PosNorth0") == "m"


def test_a_row_that_does_not_fit_is_counted_and_skipped(tmp_path: Path) -> None:
    params = Loop().params
    log = _open(tmp_path / "log.bin", params)
    good = [0.25 if kind is float else 1 for _, kind in dataflash.record_columns(TickRecord)]
    bad = list(good)
    bad[TickRecord.columns().index("mode")] = 300  # not a uint8
    log.append_row(good)
    log.append_row(bad)
    log.append_row(good)
    log.close()
    assert (log.rows, log.rows_refused) == (2, 1)
    assert len([m for m in _messages(tmp_path / "log.bin") if m.get_type() == "EST"]) == 2
