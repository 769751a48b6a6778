"""The golden run (tests/golden/run.py) gives, byte for byte, the tick log, truth and messages
kept under tests/golden/data/. A difference is a change of behaviour: either a bug, or a change
meant to alter the flight, after which `scripts/regen_golden.py --write` keeps the new files."""

from __future__ import annotations

import pytest

from autopilot.core.autopilot import TickRecord
from tests.golden.run import FILE_NAMES, GoldenFiles, first_difference, golden_run, read_golden


@pytest.fixture(scope="module")
def flown() -> GoldenFiles:
    return golden_run()


@pytest.mark.parametrize("name", FILE_NAMES)
def test_golden_run_is_byte_identical(flown: GoldenFiles, name: str) -> None:
    kept, got = read_golden()[name], flown.named()[name]
    assert got == kept, (first_difference(name, kept, got)
                         + "; if the change is meant, run scripts/regen_golden.py --write")


def test_golden_run_goes_through_the_paths_it_is_meant_to(flown: GoldenFiles) -> None:
    text = flown.messages.decode()
    for expected in ("Armed", "Mission paused", "Mission resumed", "Mission complete",
                     "Failsafe: GCS heartbeat lost", "Disarmed"):
        assert expected in text, text


def test_first_difference_names_the_tick_and_column(flown: GoldenFiles) -> None:
    ticks = bytearray(flown.ticks)
    header_end = ticks.index(b"\n") + 1
    row_bytes = 8 * len(TickRecord.columns())
    ticks[header_end + 3 * row_bytes + 8] ^= 0xFF  # tick 3, column 1 ("tick")
    assert first_difference("ticks.rgl", flown.ticks, bytes(ticks)).startswith(
        "ticks.rgl: tick 3, column tick:")
