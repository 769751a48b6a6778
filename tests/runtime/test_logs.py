"""The run folder's logs: a .tlog that pymavlink reads, flushing (log.bin: test_dataflash)."""

from __future__ import annotations

import asyncio
import struct
import time
from pathlib import Path

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import common

from autopilot.runtime.logs import BufferedLog, LogFlusher, Tlog, make_run_dir


def test_run_dirs_are_timestamped_and_unique(tmp_path: Path) -> None:
    first = make_run_dir(tmp_path / "logs", 1_797_000_000.0)
    second = make_run_dir(tmp_path / "logs", 1_797_000_000.0)
    assert first.name == "20261211-144000"
    assert second.name == "20261211-144000-1"


def test_tlog_is_read_by_pymavlink(tmp_path: Path) -> None:
    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.robust_parsing = True
    heartbeat = common.MAVLink_heartbeat_message(12, 0, 0, 19, 3, 3).pack(mav)
    ack = common.MAVLink_command_ack_message(400, 0).pack(mav)
    unix_offset_s = 1_797_000_000.0 - 50.0  # monotonic 50.0 s is that Unix time
    log = Tlog(tmp_path / "gcs.tlog", unix_offset_s)
    log.open()
    log.append_message(50.0, heartbeat)
    log.append_message(50.25, ack)
    log.close()
    data = (tmp_path / "gcs.tlog").read_bytes()
    assert struct.unpack(">Q", data[:8])[0] == 1_797_000_000_000_000
    reader = mavutil.mavlink_connection(str(tmp_path / "gcs.tlog"))
    first = reader.recv_match(blocking=False)
    second = reader.recv_match(blocking=False)
    assert first.get_type() == "HEARTBEAT" and first.type == 12
    assert second.get_type() == "COMMAND_ACK" and second.command == 400
    np.testing.assert_allclose(second._timestamp, 1_797_000_000.25)
    assert reader.recv_match(blocking=False) is None


def test_flusher_writes_every_period_and_closes_on_stop(tmp_path: Path) -> None:
    log = BufferedLog(tmp_path / "pm.jsonl")
    log.open(b"head\n")
    flusher = LogFlusher([log], lambda text, problem: None, period_s=0.01)

    async def scenario() -> None:
        async with asyncio.TaskGroup() as group:
            group.create_task(flusher.run())
            log.append(b"one\n")
            deadline = time.monotonic() + 5.0
            while log.bytes_written == len(b"head\n") and time.monotonic() < deadline:
                await asyncio.sleep(0.005)
            assert (tmp_path / "pm.jsonl").read_bytes() == b"head\none\n"  # while running
            log.append(b"two\n")
            flusher.stop()

    asyncio.run(asyncio.wait_for(scenario(), 10.0))
    assert (tmp_path / "pm.jsonl").read_bytes() == b"head\none\ntwo\n"
