"""The ground-station end of the MAVLink log protocol: list the vehicle's logs, download one.

`list_logs` sends LOG_REQUEST_LIST(0, 0xFFFF) and collects LOG_ENTRY until it has num_logs of
them (resending while some are missing). `download_log` asks for the whole log and writes each
LOG_DATA at its offset; the log has ended when a LOG_DATA shorter than 90 bytes (or of count 0)
has come and every chunk before it is there. When nothing comes for `GAP_WAIT_S` it asks again
for what is missing: each hole, or the rest from the highest chunk received (MAVProxy's `log`
module recovers the same way). LOG_REQUEST_END closes the transfer either way.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from gcs_scripts.link import GcsError, Link, Message
from gcs_scripts.progress import Progress

CHUNK = 90
ALL = 0xFFFFFFFF
GAP_WAIT_S = 0.5
MAX_GAP_REQUESTS = 20
PROGRESS_PERIOD_S = 0.25


@dataclass(frozen=True, slots=True)
class LogEntry:
    """One log on the vehicle (a LOG_ENTRY)."""

    log_id: int
    size_bytes: int
    time_utc_s: int


def list_logs(link: Link) -> list[LogEntry]:
    """The vehicle's logs, by id.

    Raises:
        GcsError: no complete list within the time-out.
    """
    vehicle = link.vehicle
    entries: dict[int, LogEntry] = {}
    expected: int | None = None

    def request() -> None:
        link.mav.log_request_list_send(vehicle.system, vehicle.component, 0, 0xFFFF)

    request()
    deadline = link.deadline()
    while expected is None or len(entries) < expected:
        msg = link.receive(["LOG_ENTRY"], deadline, resend=request)
        if msg is None:
            got = "no LOG_ENTRY" if expected is None else f"{len(entries)} of {expected} logs"
            raise GcsError(f"log list incomplete within {link.timeout_s:g} s ({got})")
        expected = int(msg.num_logs)
        if expected:
            entries[int(msg.id)] = LogEntry(int(msg.id), int(msg.size), int(msg.time_utc))
        deadline = link.deadline()
    return [entries[k] for k in sorted(entries)]


def download_log(link: Link, entry: LogEntry, progress: Progress) -> bytes:
    """Log `entry`'s bytes, whole.

    Raises:
        GcsError: the vehicle stopped sending for the time-out, or says the log does not exist.
    """
    vehicle = link.vehicle
    data = bytearray()
    have: set[int] = set()
    end: int | None = None

    def ask(offset: int, count: int) -> None:
        link.mav.log_request_data_send(vehicle.system, vehicle.component, entry.log_id,
                                       offset, count)

    def ours(msg: Message) -> bool:
        return bool(msg.id == entry.log_id)

    ask(0, ALL)
    texts = len(link.statustexts)
    last_progress = next_progress = time.monotonic()
    try:
        while end is None or len(have) < -(-end // CHUNK):
            msg = link.receive(["LOG_DATA"], time.monotonic() + GAP_WAIT_S, ours)
            if msg is None:
                if time.monotonic() - last_progress > link.timeout_s:
                    said = "; ".join(link.new_statustexts(texts))
                    raise GcsError(f"log {entry.log_id}: no data for {link.timeout_s:g} s at "
                                   f"{len(have) * CHUNK} bytes" + (f" ({said})" if said else ""))
                _ask_missing(ask, have)
                continue
            count = min(int(msg.count), CHUNK)
            offset = int(msg.ofs)
            if count < CHUNK:
                end = offset + count if end is None else min(end, offset + count)
            if count:
                if len(data) < offset + count:
                    data.extend(bytes(offset + count - len(data)))
                data[offset:offset + count] = bytes(msg.data[:count])
                have.add(offset // CHUNK)
                last_progress = time.monotonic()
            if time.monotonic() >= next_progress:
                progress(min(len(have) * CHUNK, entry.size_bytes), entry.size_bytes)
                next_progress = time.monotonic() + PROGRESS_PERIOD_S
        if end == 0 and entry.size_bytes:
            said = "; ".join(link.new_statustexts(texts))
            raise GcsError(f"log {entry.log_id} sent nothing" + (f" ({said})" if said else ""))
    finally:
        link.mav.log_request_end_send(vehicle.system, vehicle.component)
    progress(entry.size_bytes, entry.size_bytes)
    return bytes(data[:end])


def _ask_missing(ask: Callable[[int, int], None], have: set[int]) -> None:
    """Ask for each hole below the highest chunk received (at most MAX_GAP_REQUESTS of them),
    or for the rest after it when there is none."""
    highest = max(have, default=-1)
    holes = sorted(set(range(highest)) - have)
    if not holes:
        ask((highest + 1) * CHUNK, ALL)
        return
    runs: list[tuple[int, int]] = []  # [first, last] chunk
    for chunk in holes:
        if runs and runs[-1][1] == chunk - 1:
            runs[-1] = (runs[-1][0], chunk)
        else:
            runs.append((chunk, chunk))
    for first, last in runs[:MAX_GAP_REQUESTS]:
        ask(first * CHUNK, (last + 1 - first) * CHUNK)
