"""The golden run: one fixed lockstep flight whose tick log, truth and messages are kept as files.

`golden_run()` flies the core against the SimulatedMcu (seed 3, the 5 % heavy plant of
`tests.closed_loop.harness`) for 40 s of vehicle time through most of the core's paths:

- 0-5 s disarmed (HOLD) while the IMU calibrates;
- 5 s armed in ALT_HOLD, depth target 0.25 m;
- 11 s GUIDED, depth 0.30 m and pitch -5 deg;
- 15 s a four-item mission in AUTO (`MISSION`: a depth change, a hold, a pitch leg diving at
  2 cm/s, a hold), paused at 17 s and resumed at 18.5 s, ending in ALT_HOLD (MIS_END_ACTION 0);
- 32 s STABILIZE with pilot sticks, 35 s MANUAL, 37 s SURFACE, 39 s disarmed (forced: it is
  still under water, where an unforced disarm is refused, docs/safety.md).

It returns three files byte for byte: the tick records at full precision (the float64 format of
the daemon's former `ticks.rgl`: a JSON header line, then len(columns) little-endian float64 per
tick; the daemon's log.bin holds float32), the truth CSV (the SITL runner's `TruthWriter`) and
one line per operator message and item reached. The copies under `tests/golden/data/` are
regenerated only on purpose, by `scripts/regen_golden.py`.
"""

from __future__ import annotations

import gzip
import io
import json
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.mission_items import MissionCommand
from autopilot.core.state import Decision, MissionItem, Mode
from sitl.truth import TruthWriter
from tests.closed_loop.harness import TICK_S, Loop

DATA_DIR = Path(__file__).resolve().parent / "data"
TICKS_MAGIC = b"REEFGLIDER-TICKLOG 1 "
FILE_NAMES = ("ticks.rgl", "truth.csv", "messages.txt")
SEED = 3
DURATION_S = 40.0
PARAMS = {"MIS_END_ACTION": 0.0, "HOVER_TIME": 1.0, "HOVER_BAND": 0.03, "PSTN_DEADBAND": 0.5}
START_DEPTH_M = 0.4
START_PISTONS_MM = (81.0, 81.0, 81.0, 81.0)

_GLOBAL_RELATIVE_ALT, _MISSION_FRAME = 3, 2


def _item(seq: int, command: MissionCommand, frame: int, param1: float = 0.0,
          param3: float = 0.0, x: int = 0, z: float = 0.0) -> MissionItem:
    return MissionItem(seq, frame, int(command), int(seq == 0), 1, param1, 0.0, param3, 0.0,
                       x, 0, z)


MISSION = (
    _item(0, MissionCommand.NAV_CONTINUE_AND_CHANGE_ALT, _GLOBAL_RELATIVE_ALT, z=-0.25),
    _item(1, MissionCommand.NAV_LOITER_TIME, _GLOBAL_RELATIVE_ALT, param1=2.0, z=-0.25),
    _item(2, MissionCommand.NAV_ATTITUDE_TIME, _MISSION_FRAME, param1=3.0, param3=-8.0, x=-20),
    _item(3, MissionCommand.NAV_LOITER_TIME, _GLOBAL_RELATIVE_ALT, param1=1.5, z=-0.30),
)


@dataclass(frozen=True, slots=True)
class GoldenFiles:
    """The run's three files, in `FILE_NAMES` order."""

    ticks: bytes
    truth: bytes
    messages: bytes

    def named(self) -> dict[str, bytes]:
        """Each file's bytes by its name under `DATA_DIR`."""
        return dict(zip(FILE_NAMES, (self.ticks, self.truth, self.messages), strict=True))


def _accept(decision: Decision) -> None:
    assert decision.accepted, decision.reason


def _set(ap: Autopilot, name: str, value: float) -> None:
    ap.params.set(name, value)


def _alt_hold(ap: Autopilot) -> None:
    ap.gcs_heartbeat()
    _accept(ap.request_arm(True, False))
    _accept(ap.request_mode(Mode.ALT_HOLD))
    _accept(ap.set_guided_target(depth_m=0.10))


def _guided(ap: Autopilot) -> None:
    _accept(ap.request_mode(Mode.GUIDED))
    _accept(ap.set_guided_target(depth_m=0.15, pitch_rad=math.radians(-5.0)))


def _mission(ap: Autopilot) -> None:
    _accept(ap.replace_mission(MISSION))
    _accept(ap.start_mission(0))


def _stabilize(ap: Autopilot) -> None:
    _accept(ap.request_mode(Mode.STABILIZE))
    ap.manual_control(0.2, -0.1, 0.6, 0.0)


OPERATOR: tuple[tuple[float, Callable[[Autopilot], None]], ...] = (
    (5.0, _alt_hold),
    (9.0, lambda ap: _set(ap, "CTRL_TYPE", 0.0)),
    (11.0, _guided),
    (13.0, lambda ap: _set(ap, "CTRL_TYPE", 1.0)),
    (15.0, _mission),
    (17.0, lambda ap: _accept(ap.pause_mission())),
    (18.5, lambda ap: _accept(ap.resume_mission())),
    (32.0, _stabilize),
    (35.0, lambda ap: _accept(ap.request_mode(Mode.MANUAL))),
    (37.0, lambda ap: _accept(ap.request_mode(Mode.SURFACE))),
    (39.0, lambda ap: _accept(ap.request_arm(False, True))),
)
"""What the operator does, at which vehicle time (s), before that tick's frame."""


def golden_run() -> GoldenFiles:
    """Fly the golden run and return its files."""
    loop = Loop(params=PARAMS, seed=SEED, start_depth_m=START_DEPTH_M, pistons_mm=START_PISTONS_MM)
    actions = {round(t_s / TICK_S): action for t_s, action in OPERATOR}
    truth = io.StringIO()
    truth_writer = TruthWriter(truth)
    messages: list[str] = []
    columns = TickRecord.columns()
    row_format = struct.Struct(f"<{len(columns)}d")
    ticks = [TICKS_MAGIC + json.dumps({"columns": list(columns)}).encode() + b"\n"]
    for tick in range(round(DURATION_S / TICK_S)):
        action = actions.get(tick)
        if action is not None:
            action(loop.autopilot)
        result = loop.autopilot.tick(loop.mcu.sensor_frame())
        loop.mcu.apply(result.command.target_mm, result.command.flags)
        loop.mcu.advance()
        ticks.append(row_format.pack(*result.record.row()))
        truth_writer.write(loop.mcu.state)
        t_s = result.record.t_s
        messages.extend(f"{t_s:.2f} severity {int(m.severity)}: {m.text}\n"
                        for m in loop.autopilot.drain_messages())
        messages.extend(f"{t_s:.2f} item reached: {seq}\n"
                        for seq in loop.autopilot.drain_items_reached())
    return GoldenFiles(b"".join(ticks), truth.getvalue().encode(), "".join(messages).encode())


def golden_path(name: str) -> Path:
    """Where the kept copy of file `name` lives (gzip-compressed)."""
    return DATA_DIR / f"{name}.gz"


def read_golden() -> dict[str, bytes]:
    """The kept copies, decompressed, by file name."""
    return {name: gzip.decompress(golden_path(name).read_bytes()) for name in FILE_NAMES}


def first_difference(name: str, kept: bytes, got: bytes) -> str:
    """Where two versions of file `name` first differ, for a person: the tick and the column of
    the tick log, the line of a text file."""
    if name == FILE_NAMES[0] and kept.split(b"\n", 1)[0] == got.split(b"\n", 1)[0]:
        header, kept_rows = kept.split(b"\n", 1)
        got_rows = got.split(b"\n", 1)[1]
        columns = TickRecord.columns()
        width = 8 * len(columns)
        for offset in range(0, min(len(kept_rows), len(got_rows)), 8):
            if kept_rows[offset:offset + 8] != got_rows[offset:offset + 8]:
                row, column = divmod(offset // 8, len(columns))
                (was,), (now,) = (struct.unpack("<d", rows[offset:offset + 8])
                                  for rows in (kept_rows, got_rows))
                return f"{name}: tick {row}, column {columns[column]}: {was!r} -> {now!r}"
        return f"{name}: {len(kept_rows) // width} ticks kept, {len(got_rows) // width} now"
    for number, (was_line, now_line) in enumerate(
            zip(kept.splitlines(), got.splitlines(), strict=False), start=1):
        if was_line != now_line:
            return f"{name}: line {number}: {was_line[:120]!r} -> {now_line[:120]!r}"
    return f"{name}: {len(kept.splitlines())} lines kept, {len(got.splitlines())} now"
