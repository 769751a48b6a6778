"""The log protocol through the endpoint: list, download byte for byte, resume by offset, the
end of a log, a log that does not exist or was erased, two ground stations at once, pacing."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import pytest

from autopilot.protocol.gcs.events import LogEraseRequested
from autopilot.protocol.gcs.log_service import ALL, CHUNK, LogFileInfo, LogGone, LogTransferConfig
from tests.protocol.fakes import FakeGcs, Harness


class FakeLogFiles:
    """Logs in memory; `loading` keys answer None until released, as a slow disk would."""

    def __init__(self, files: dict[str, bytes]) -> None:
        self.files = dict(files)
        self.loading: set[str] = set()
        self.reads = 0

    def logs(self) -> Sequence[LogFileInfo]:
        return [LogFileInfo(key, len(data), 1_797_000_000 + k)
                for k, (key, data) in enumerate(sorted(self.files.items()))]

    def read(self, key: str, offset: int, length: int) -> bytes | None:
        if key not in self.files:
            raise LogGone(key)
        if key in self.loading:
            return None
        self.reads += 1
        return self.files[key][offset:offset + length]


def _data(size: int, seed: int = 0) -> bytes:
    return bytes((k * 7 + seed) % 251 for k in range(size))


def _setup(*gcs: FakeGcs, files: dict[str, bytes] | None = None,
           config: LogTransferConfig | None = None) -> tuple[Harness, FakeLogFiles]:
    logs = FakeLogFiles(files if files is not None else
                        {"20261212-070000": _data(1000), "20261212-080000": _data(900, 3)})
    return Harness(*gcs, log_files=logs, log_transfer=config), logs


def _request(h: Harness, gcs: FakeGcs, log_id: int, ofs: int = 0, count: int = ALL) -> None:
    h.send(gcs, gcs.mav.log_request_data_encode(1, 1, log_id, ofs, count))


def _assemble(chunks: list[Any]) -> bytes:
    out = bytearray()
    for chunk in chunks:
        assert chunk.ofs == len(out)
        out += bytes(chunk.data[:chunk.count])
    return bytes(out)


def test_no_logs_is_one_entry_with_num_logs_zero() -> None:
    gcs = FakeGcs("a")
    h, _ = _setup(gcs, files={})
    h.send(gcs, gcs.mav.log_request_list_encode(1, 1, 0, 0xFFFF))
    (entry,) = gcs.received("LOG_ENTRY")
    assert (entry.id, entry.num_logs, entry.last_log_num, entry.size) == (0, 0, 0, 0)


def test_the_list_numbers_logs_from_zero_oldest_first() -> None:
    gcs = FakeGcs("a")
    h, _ = _setup(gcs, files={f"run{k:02d}": _data(100 + k) for k in range(20)})
    h.send(gcs, gcs.mav.log_request_list_encode(1, 1, 0, 0xFFFF))
    h.run_until(1.0)
    entries = gcs.received("LOG_ENTRY")
    assert [e.id for e in entries] == list(range(20))
    assert {(e.num_logs, e.last_log_num) for e in entries} == {(20, 19)}
    assert [e.size for e in entries] == [100 + k for k in range(20)]
    assert entries[3].time_utc == 1_797_000_003
    gcs.clear()
    h.send(gcs, gcs.mav.log_request_list_encode(1, 1, 5, 6))
    h.run_until(2.0)
    assert [e.id for e in gcs.received("LOG_ENTRY")] == [5, 6]


def test_a_download_is_byte_identical_and_ends_with_a_short_chunk() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    _request(h, gcs, 0)
    h.run_until(1.0)
    chunks = gcs.received("LOG_DATA")
    assert _assemble(chunks) == logs.files["20261212-070000"]
    assert [c.count for c in chunks] == [CHUNK] * 11 + [10]
    assert {c.id for c in chunks} == {0}


def test_a_size_that_is_a_multiple_of_90_ends_with_count_zero() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    _request(h, gcs, 1)
    h.run_until(1.0)
    chunks = gcs.received("LOG_DATA")
    assert _assemble(chunks) == logs.files["20261212-080000"]
    assert [c.count for c in chunks] == [CHUNK] * 10 + [0]
    assert chunks[-1].ofs == 900


def test_resume_by_offset_and_queued_gap_requests() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    _request(h, gcs, 0, 450, 180)
    _request(h, gcs, 0, 90, 90)
    h.run_until(1.0)
    got = [(c.ofs, bytes(c.data[:c.count])) for c in gcs.received("LOG_DATA")]
    data = logs.files["20261212-070000"]
    assert got == [(90, data[90:180]), (450, data[450:540]), (540, data[540:630])]  # lowest first


def test_a_request_again_for_the_rest_sends_nothing_twice() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs, config=LogTransferConfig(bytes_per_s=900.0))  # the least: 2 kB/s
    _request(h, gcs, 0)
    h.run_until(0.35)
    after = max(c.ofs for c in gcs.received("LOG_DATA")) + CHUNK
    _request(h, gcs, 0, after)  # MAVProxy after 0.7 s without data: "the rest from here"
    h.run_until(3.0)
    offsets = [c.ofs for c in gcs.received("LOG_DATA")]
    assert offsets == sorted(set(offsets))  # each chunk once, in order
    assert _assemble(gcs.received("LOG_DATA")) == logs.files["20261212-070000"]


def test_past_the_end_and_a_log_that_does_not_exist() -> None:
    gcs = FakeGcs("a")
    h, _ = _setup(gcs)
    _request(h, gcs, 0, 5000)
    (end,) = gcs.received("LOG_DATA")
    assert (end.id, end.ofs, end.count) == (0, 5000, 0)
    gcs.clear()
    _request(h, gcs, 7)
    h.run_until(0.5)
    (end,) = gcs.received("LOG_DATA")
    assert (end.id, end.count) == (7, 0)
    assert any("Log 7 does not exist (2 logs)" in t.text for t in gcs.received("STATUSTEXT"))


def test_erase_is_refused_while_armed_and_stops_transfers_otherwise() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    h.vehicle.current = replace(h.vehicle.current, armed=True)
    h.send(gcs, gcs.mav.log_erase_encode(1, 1))
    h.run_until(0.1)
    assert not h.endpoint.events()
    assert any("refused while armed" in t.text for t in gcs.received("STATUSTEXT"))
    h.vehicle.current = replace(h.vehicle.current, armed=False)
    logs.loading.add("20261212-070000")  # a download waiting on the disk
    _request(h, gcs, 0)
    h.send(gcs, gcs.mav.log_erase_encode(1, 1))
    assert h.endpoint.events() == [LogEraseRequested()]
    logs.files.clear()  # what the runtime does
    logs.loading.clear()
    gcs.clear()
    h.run_until(1.0)
    assert not gcs.received("LOG_DATA")  # the transfer stopped
    _request(h, gcs, 0)  # the erased log
    (end,) = gcs.received("LOG_DATA")
    assert end.count == 0


def test_a_log_removed_during_the_download_ends_it_with_a_reason() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs, config=LogTransferConfig(bytes_per_s=900.0))
    _request(h, gcs, 0)
    h.run_until(0.2)
    assert 0 < len(gcs.received("LOG_DATA")) < 12
    del logs.files["20261212-070000"]
    h.run_until(1.0)
    assert gcs.received("LOG_DATA")[-1].count == 0
    assert any("was removed during the download" in t.text for t in gcs.received("STATUSTEXT"))


def test_a_slow_disk_delays_the_data_without_losing_any() -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    logs.loading.add("20261212-070000")
    _request(h, gcs, 0)
    h.run_until(0.5)
    assert not gcs.received("LOG_DATA")
    logs.loading.clear()
    h.run_until(1.0)
    assert _assemble(gcs.received("LOG_DATA")) == logs.files["20261212-070000"]


def test_two_ground_stations_download_at_once_each_at_its_own_pace() -> None:
    first, second = FakeGcs("a"), FakeGcs("b", system_id=254)
    big = _data(90 * 400)
    h, logs = _setup(first, second, files={"a": big, "b": _data(90 * 400, 5)},
                     config=LogTransferConfig(bytes_per_s=36_000.0))  # starts at 9000
    _request(h, first, 0)
    _request(h, second, 1)
    h.run_until(1.0)
    for gcs in (first, second):
        sent = len(gcs.received("LOG_DATA"))
        assert 95 <= sent <= 100 + 9000 * 0.02 / CHUNK + 1  # 100 chunks/s, plus a burst
    h.run_until(5.0)
    assert _assemble(first.received("LOG_DATA")[:-1]) == logs.files["a"]
    assert _assemble(second.received("LOG_DATA")[:-1]) == logs.files["b"]


def test_a_client_that_loses_data_is_sent_less() -> None:
    gcs = FakeGcs("a")
    h, _ = _setup(gcs, files={"a": _data(90 * 2000)},
                  config=LogTransferConfig(bytes_per_s=36_000.0))  # starts at 9000 bytes/s
    _request(h, gcs, 0)
    h.run_until(1.0)
    fast = len(gcs.received("LOG_DATA"))
    _request(h, gcs, 0, 90, 90)  # a gap: lost on the way
    _request(h, gcs, 0, 270, 90)  # another gap seen at the same time: the same loss
    h.run_until(1.6)
    _request(h, gcs, 0, 180, 90)  # a loss later on
    gcs.clear()
    h.run_until(2.6)
    assert len(gcs.received("LOG_DATA")) <= fast / 4 + 3  # halved twice, not three times
    assert len(gcs.received("LOG_DATA")) >= fast / 4 - 3


def test_request_end_and_a_closed_channel_stop_the_transfer() -> None:
    first, second = FakeGcs("a"), FakeGcs("b")
    h, _ = _setup(first, second, config=LogTransferConfig(bytes_per_s=900.0))
    _request(h, first, 0)
    _request(h, second, 0)
    h.send(first, first.mav.log_request_end_encode(1, 1))
    h.endpoint.remove_channel("b")
    before = len(first.received("LOG_DATA"))
    h.run_until(2.0)
    assert len(first.received("LOG_DATA")) == before
    assert h.endpoint.next_deadline() is not None  # heartbeats; no log transfer is left


@pytest.mark.parametrize("count", [0, 1, 89, 90, 91])
def test_any_count_gives_exactly_those_bytes(count: int) -> None:
    gcs = FakeGcs("a")
    h, logs = _setup(gcs)
    _request(h, gcs, 0, 100, count)
    h.run_until(1.0)
    got = b"".join(bytes(c.data[:c.count]) for c in gcs.received("LOG_DATA"))
    assert got == logs.files["20261212-070000"][100:100 + count]
