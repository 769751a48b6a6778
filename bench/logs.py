"""The per-tick DataFlash log: its size, its cost on the tick path, and how fast it is read.

The tick records of a closed-loop run (core + plant in lockstep, 60 s of vehicle time in
ALT_HOLD) are written MINUTES times over (time shifted) with the daemon's `BinLog`, and, in the
same run, as the former float64 `ticks.rgl` rows for comparison. Printed:

- size: bytes per tick and MB per minute of log.bin, against float64 rows;
- tick path: `BinLog.append_row` per tick, against packing one float64 row;
- reading: pymavlink's DFReader parsing every record (what MAVExplorer and mavlogdump.py do),
  and `gcs_scripts.binlog.read_binlog` (plot, log export: DFReader's index, then numpy), as
  seconds per minute of log and as a factor of real time.

Usage:
    python bench/logs.py                # 10 minutes of log
    python bench/logs.py --minutes 2
    python bench/logs.py --smoke        # a few seconds; for tests/bench/
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink import DFReader

from autopilot.core.autopilot import TickRecord
from autopilot.core.state import Mode
from autopilot.runtime import dataflash
from autopilot.runtime.logs import BinLog
from gcs_scripts.binlog import read_binlog
from tests.closed_loop.harness import Loop

TICK_S = 0.02


def _rows(seconds: float) -> list[tuple[float | int, ...]]:
    loop = Loop()
    loop.run(3.0)
    loop.arm(Mode.ALT_HOLD)
    loop.run(seconds - 3.0)
    return [record.row() for record in loop.records]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--smoke", action="store_true")
    args = parser.parse_args(argv)
    minutes = 0.1 if args.smoke else args.minutes
    base = _rows(min(60.0, minutes * 60.0))
    ticks = round(minutes * 60.0 / TICK_S)
    t_index = TickRecord.columns().index("t_s")
    rows = []
    for k in range(ticks):
        row = list(base[k % len(base)])
        row[t_index] = k * TICK_S
        rows.append(tuple(row))
    float64 = struct.Struct(f"<{len(rows[0])}d")
    print(f"per-tick log, {minutes:g} min ({ticks} ticks), load average "
          f"{os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "log.bin"
        log = BinLog(path, dataflash.TickLayout(dataflash.record_columns(TickRecord)),
                     dataflash.Build((0, 0, 0), ""), time.time)
        log.open_with({}, lambda name: 0.0)
        start = time.perf_counter()
        for row in rows:
            log.append_row(row)
        append_s = time.perf_counter() - start
        log.close()
        start = time.perf_counter()
        old = b"".join(float64.pack(*row) for row in rows)
        pack_s = time.perf_counter() - start
        size = path.stat().st_size
        print(f"  size: {size / ticks:.0f} bytes/tick, {size / minutes / 1e6:.2f} MB/min "
              f"(float64 rows: {len(old) / ticks:.0f} bytes/tick, "
              f"{len(old) / minutes / 1e6:.2f} MB/min)")
        print(f"  tick path: append_row {append_s / ticks * 1e6:.1f} us/tick, "
              f"{append_s / pack_s:.1f}x one float64 row pack ({pack_s / ticks * 1e6:.1f} us)")
        start = time.perf_counter()
        reader = DFReader.DFReader_binary(str(path))
        records = 0
        while reader.recv_msg() is not None:
            records += 1
        dfreader_s = time.perf_counter() - start
        start = time.perf_counter()
        table = read_binlog(path)
        numpy_s = time.perf_counter() - start
        assert len(table.data) == ticks
        print(f"  DFReader, every record ({records}): {dfreader_s / minutes:.2f} s per minute "
              f"of log ({60.0 * minutes / dfreader_s:.0f}x real time)")
        print(f"  read_binlog (plot, log export): {numpy_s / minutes:.3f} s per minute "
              f"({60.0 * minutes / numpy_s:.0f}x real time, {dfreader_s / numpy_s:.0f}x "
              "faster than DFReader)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
