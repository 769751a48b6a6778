"""The daemon's per-tick DataFlash log (`log.bin`) as a table of its tick columns.

The daemon writes each tick as one record of every tick group (MCU, SIMU, EST, TARG, ...), and
declares in TCOL records which record type and field carries each column of its tick record
(docs/operator.md). This reader uses pymavlink's `DFReader` to find the formats and the records,
and numpy to decode each tick group's records at once (a DFMessage per record would take minutes
for a day's log); the result is the same `TickLog` table a `ticks.rgl` gives, with `t_s` from
TimeUS, so `plot` and `log export` read both.

A cut file (a power cut) ends in a torn record, or a tick whose groups were not all written:
the table ends at the last complete tick, and `torn_bytes` counts the bytes after it.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
from pymavlink import DFReader

from gcs_scripts.ticklog import TickLog, TickLogError

MAGIC = b"\xa3\x95\x80"  # every DataFlash log starts with the FMT of FMT
FILE_NAME = "log.bin"
_NUMPY = {"Q": "<u8", "q": "<i8", "B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4",
          "i": "<i4", "f": "<f4", "d": "<f8"}


def is_binlog(path: Path) -> bool:
    """Whether the file starts like a DataFlash log.

    Raises:
        TickLogError: it cannot be read.
    """
    try:
        with path.open("rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError as exc:
        raise TickLogError(f"{path}: {exc.strerror}") from exc


def _open(path: Path) -> DFReader.DFReader_binary:
    if not is_binlog(path):
        raise TickLogError(f"{path}: not a DataFlash log (no FMT record at the start)")
    with contextlib.redirect_stderr(io.StringIO()):  # DFReader prints about a torn end
        return DFReader.DFReader_binary(str(path))


def read_binlog(path: Path) -> TickLog:
    """The tick columns of a daemon's DataFlash log.

    Raises:
        TickLogError: the file is missing, is not a DataFlash log, or has no TCOL records (it
            was not written by the ReefGlider daemon).
    """
    reader = _open(path)
    try:
        columns: list[tuple[str, str, str]] = []  # (record type, field, column)
        while (message := reader.recv_match(type="TCOL")) is not None:
            columns.append((message.Msg, message.Field, message.Column))
        if not columns:
            raise TickLogError(f"{path}: no TCOL records: not a ReefGlider tick log")
        data = np.frombuffer(reader.data_map[:], dtype=np.uint8)  # a copy: the map closes
        tables: dict[str, np.ndarray] = {}
        for name in dict.fromkeys(record for record, _, _ in columns):
            fmt = reader.formats[reader.name_to_id[name]]
            dtype = np.dtype([("head", "V3")] + [(column, _NUMPY[char])
                                                 for column, char in zip(fmt.columns, fmt.format,
                                                                         strict=True)])
            offsets = np.asarray(reader.offsets[fmt.type], dtype=np.int64)
            offsets = offsets[offsets + fmt.len <= len(data)]
            raw = data[offsets[:, None] + np.arange(fmt.len)]
            tables[name] = raw.reshape(-1).view(dtype)
        ticks = min(len(table) for table in tables.values())
        first = next(iter(tables.values()))
        out = np.empty((ticks, len(columns) + 1), dtype=np.float64)
        out[:, 0] = first["TimeUS"][:ticks] / 1e6
        for k, (record, field, _) in enumerate(columns, start=1):
            out[:, k] = tables[record][field][:ticks]
        ends = [offset + fmt.len for type_id, fmt in reader.formats.items()
                for offset in reader.offsets[type_id][-2:] if offset + fmt.len <= len(data)]
        torn = len(data) - max(ends, default=len(data))
    finally:
        reader.close()
    out.setflags(write=False)
    return TickLog(("t_s", *(column for _, _, column in columns)), out, torn)
