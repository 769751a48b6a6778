"""The shared MCU-link vectors (firmware/tests/vectors.txt), from the Python side.

The firmware's C++ tests check the same file: the same bytes decode to the same fields and the
same streams give the same counters at both ends."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "firmware" / "tests" / "vectors.txt"


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("gen_link_vectors",
                                                  ROOT / "scripts" / "gen_link_vectors.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _vectors(kind: str) -> list[tuple[str, bytes, dict[str, str]]]:
    found = []
    for line in VECTORS.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            continue
        words = line.split()
        if words[0] == kind:
            fields = dict(word.split("=", 1) for word in words[3:])
            found.append((words[1], bytes.fromhex(words[2]), fields))
    return found


def _same(expected: str, got: float) -> bool:
    value = float(expected)
    return math.isnan(got) if math.isnan(value) else got == value


def test_the_committed_vectors_are_what_the_python_link_produces_now() -> None:
    # Re-encodes every frame and re-feeds every stream to an McuEmulator.
    assert _generator().main(["--check"]) == 0


def test_sensor_vectors_decode_at_the_daemon_field_for_field() -> None:
    vectors = _vectors("sensors")
    assert len(vectors) >= 3
    for name, data, fields in vectors:
        link = McuLink()
        link.receive_data(data, 0.0)
        assert link.stats.frames_received == 1, name
        event = link.events_received()[0]
        assert isinstance(event, SensorFrameReceived)
        frame = event.frame
        assert frame.tick == int(fields["tick"])
        assert frame.mcu_time_us == int(fields["time_boot_us"])
        assert all(_same(e, g) for e, g in zip(fields["q"].split(","), frame.quat_wxyz,
                                                strict=True))
        assert all(_same(e, g) for e, g in zip(fields["piston"].split(","), frame.piston_mm,
                                                strict=True))
        assert _same(fields["pressure"], frame.pressure_pa)
        assert int(frame.status) == int(fields["status"])


def test_every_fault_the_issue_names_has_a_stream_vector() -> None:
    names = {name for name, _, _ in _vectors("stream")}
    for wanted in ("garbage_then_command", "bad_crc_then_good", "wrong_crc_extra",
                   "truncated_then_good", "mavlink1_heartbeat", "target_nan",
                   "target_above_stroke", "flood_same_tick", "unknown_message_id"):
        assert wanted in names
