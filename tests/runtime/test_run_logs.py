"""The run folders as the log protocol sees them: listing, reads served from blocks loaded off
the loop (also of the growing current log), erase and the size cap (never the current run)."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from pathlib import Path

import pytest

from autopilot.protocol.gcs.log_service import LogGone
from autopilot.runtime.run_logs import BLOCK_BYTES, RunLogs, prune_runs, scan_runs


def _run(log_dir: Path, name: str, size: int, seed: int = 0) -> bytes:
    folder = log_dir / name
    folder.mkdir(parents=True)
    data = bytes((k * 13 + seed) % 256 for k in range(size))
    (folder / "log.bin").write_bytes(data)
    (folder / "gcs.tlog").write_bytes(b"t" * 1000)
    return data


async def _read(logs: RunLogs, key: str, offset: int, length: int) -> bytes:
    for _ in range(500):
        data = logs.read(key, offset, length)
        if data is not None:
            return data
        await asyncio.sleep(0.002)
    raise AssertionError("never loaded")


def _with_logs(logs: RunLogs, body: Callable[[], Awaitable[None]]) -> None:
    async def scenario() -> None:
        async with asyncio.TaskGroup() as group:
            group.create_task(logs.run())
            for _ in range(500):
                if logs.logs():
                    break
                await asyncio.sleep(0.002)
            try:
                await body()
            finally:
                logs.stop()

    asyncio.run(asyncio.wait_for(scenario(), 20.0))


def test_logs_are_the_run_folders_oldest_first_and_reads_match_the_files(
        tmp_path: Path) -> None:
    old = _run(tmp_path, "20261212-070000", 3 * BLOCK_BYTES + 123)
    _run(tmp_path, "20261212-070000-1", 10, seed=1)
    (tmp_path / "runner.log").write_text("not a run")
    (tmp_path / "notes").mkdir()  # not a run either: never listed, never removed
    current = tmp_path / "20261212-080000"
    current.mkdir()
    written = bytearray(b"\xa3\x95\x80" + bytes(500))
    (current / "log.bin").write_bytes(written)
    logs = RunLogs(tmp_path, current, lambda: len(written), None, lambda text, bad: None)

    async def body() -> None:
        entries = logs.logs()
        assert [e.key for e in entries] == ["20261212-070000", "20261212-070000-1",
                                            "20261212-080000"]
        assert entries[0].size_bytes == len(old)
        assert entries[0].time_utc_s == 1_797_058_800  # 2026-12-12 07:00:00 UTC
        for offset in (0, BLOCK_BYTES - 45, 2 * BLOCK_BYTES + 7, len(old) - 30):
            assert await _read(logs, "20261212-070000", offset, 90) == old[offset:offset + 90]
        # The current log grows after a block of it was loaded: the new bytes are read.
        assert await _read(logs, "20261212-080000", 450, 90) == bytes(written[450:540])
        written.extend(range(200))
        (current / "log.bin").write_bytes(written)
        assert logs.logs()[-1].size_bytes == len(written)
        assert await _read(logs, "20261212-080000", 480, 90) == bytes(written[480:570])
        with pytest.raises(LogGone):
            logs.read("20261212-060000", 0, 90)

    _with_logs(logs, body)
    assert (tmp_path / "notes").is_dir() and (tmp_path / "runner.log").exists()


def test_erase_keeps_the_current_run_and_what_is_not_a_run(tmp_path: Path) -> None:
    for k in range(3):
        _run(tmp_path, f"20261212-07000{k}", 100)
    current = tmp_path / "20261212-080000"
    _run(tmp_path, current.name, 100)
    (tmp_path / "runner.log").write_text("x")
    said: list[str] = []
    logs = RunLogs(tmp_path, current, lambda: 100, None, lambda text, bad: said.append(text))

    async def body() -> None:
        logs.request_erase()
        for _ in range(500):
            if said:
                break
            await asyncio.sleep(0.002)
        assert [e.key for e in logs.logs()] == [current.name]

    _with_logs(logs, body)
    assert said == ["Erased 3 logs (the current one is kept)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [current.name, "runner.log"]


def test_the_cap_removes_the_oldest_runs_first_never_the_current_one(tmp_path: Path) -> None:
    for k in range(5):
        _run(tmp_path, f"20261212-07000{k}", 9000)  # 10 kB a run with its tlog
    removed = prune_runs(tmp_path, "20261212-070000", 30_000)
    assert [r.name for r in removed] == ["20261212-070001", "20261212-070002"]
    assert [r.name for r in scan_runs(tmp_path)] == ["20261212-070000", "20261212-070003",
                                                   "20261212-070004"]
    removed = prune_runs(tmp_path, "20261212-070004", 1)
    assert [r.name for r in scan_runs(tmp_path)] == ["20261212-070004"]  # over the cap alone
    assert len(removed) == 2


def test_the_daemon_prunes_at_start(tmp_path: Path) -> None:
    for k in range(4):
        _run(tmp_path, f"20261212-07000{k}", 9000)
    current = tmp_path / "20261212-080000"
    _run(tmp_path, current.name, 9000)
    logs = RunLogs(tmp_path, current, lambda: 9000, 25_000, lambda text, bad: None)

    async def body() -> None:
        assert [e.key for e in logs.logs()] == ["20261212-070003", current.name]

    _with_logs(logs, body)
