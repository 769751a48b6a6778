"""The MAVLink log protocol: list, download and erase the runs' logs (common.xml LOG_*).

Log ids are 0 .. N-1, oldest first. common.xml lets a vehicle start at 0 or 1; QGroundControl
(`LogDownloadController::_logEntry`) takes the id itself as the row of its table unless the
autopilot is ArduPilot (whose ids start at 1), and this vehicle is MAV_AUTOPILOT_GENERIC, so its
ids start at 0, as PX4's do. The files come from a `LogFiles` (the runtime's view of the log
directory); this service only reads what it hands over, so it stays sans-IO.

- LOG_REQUEST_LIST(start, end): LOG_ENTRY for every id from start to min(end, N-1), paced; with
  no logs one LOG_ENTRY with id 0 and num_logs 0 (common.xml). `last_log_num` is N-1.
- LOG_REQUEST_DATA(id, ofs, count): the bytes [ofs, ofs + count) clipped to the log's size, as
  LOG_DATA of 90 bytes (the last one shorter). A request that reaches the end of the log ends
  with a short LOG_DATA, or with one of count 0 at the end when the size is a multiple of 90 (a
  count below 90 is how MAVProxy and QGroundControl see the end). Requests from one partner
  for the same log are merged into one set of byte ranges, sent lowest first (MAVProxy asks for
  every gap it saw at once, and again for the rest when data is late: nothing is sent twice);
  one for another log starts a new transfer. An offset at or past the end is answered with
  count 0; an id that does not exist (never did, or erased) with count 0 and a STATUSTEXT.
  Each partner has its own transfer and its own pace, at most `LogTransferConfig.bytes_per_s`:
  a request for bytes already sent (a client filling a gap, or asking again after a silence)
  means some were lost on the way (a slow client's socket buffer, a radio), and halves the
  pace; a download starts at a quarter of the most, and every RATE_STEP_BYTES sent without
  such a request raise the pace by a quarter. The frames
  per poll are shared round-robin, so two ground stations downloading at once both progress
  and the tick is never starved.
- LOG_ERASE: refused with a STATUSTEXT while armed (ArduPilot refuses too); otherwise every
  transfer stops and `LogEraseRequested` goes to the runtime, which keeps the current run.
- LOG_REQUEST_END: the partner's transfer stops.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.state import Severity, StatusText
from autopilot.protocol.gcs.events import LogEraseRequested
from autopilot.protocol.gcs.routing import Outbox, Partner

CHUNK = 90  # LOG_DATA.data
ALL = 0xFFFFFFFF
MAX_QUEUED_RANGES = 64
ENTRIES_PER_POLL = 8
BURST_S = 0.02  # a partner's budget holds at most this much of its rate, s
MIN_RATE = 2_000.0  # bytes/s: the pace never drops below this
RATE_STEP_BYTES = 32 * 1024  # sent without a sign of loss, the pace goes up by RATE_INCREASE
RATE_INCREASE = 1.25
START_FRACTION = 0.25  # a download starts at this fraction of the configured pace
LOSS_EVENT_S = 0.5  # requests for sent bytes within this of a slow-down are the same loss, s


class LogGone(Exception):
    """The log was removed while it was being read."""


@dataclass(frozen=True, slots=True)
class LogFileInfo:
    """One log as the runtime sees it.

    Attributes:
        key: a name that stays the same while the log exists (its run folder).
        size_bytes: its size now, bytes.
        time_utc_s: when it started, Unix s (0 when unknown).
    """

    key: str
    size_bytes: int
    time_utc_s: int


class LogFiles(Protocol):
    """The logs on the vehicle, oldest first (the runtime implements it)."""

    def logs(self) -> Sequence[LogFileInfo]:
        """Every log, oldest first; the index is the log id."""
        ...

    def read(self, key: str, offset: int, length: int) -> bytes | None:
        """`length` bytes at `offset` (fewer only at the end of the file), or None while they
        are being loaded (ask again at a later poll).

        Raises:
            LogGone: the log no longer exists.
        """
        ...


class _NoLogs:
    def logs(self) -> Sequence[LogFileInfo]:
        return ()

    def read(self, key: str, offset: int, length: int) -> bytes | None:
        raise LogGone(key)


NO_LOGS: LogFiles = _NoLogs()
"""A vehicle without logs (an endpoint built without any)."""


@dataclass(frozen=True, slots=True)
class LogTransferConfig:
    """Pacing of the log protocol.

    Attributes:
        bytes_per_s: the most LOG_DATA payload per partner, bytes/s.
        period_s: how often a transfer in progress is polled, s.
        frames_per_poll: LOG_DATA and LOG_ENTRY frames per poll, all partners together.
    """

    bytes_per_s: float = 200_000.0
    period_s: float = 0.01
    frames_per_poll: int = 32


@dataclass(slots=True)
class _Listing:
    entries: tuple[LogFileInfo, ...]
    next_id: int
    last_id: int


@dataclass(slots=True)
class _Download:
    log_id: int
    key: str
    size: int
    ranges: list[tuple[int, int]] = field(default_factory=list)  # [ofs, end), sorted, disjoint
    budget: float = 0.0
    last_s: float = 0.0
    rate: float = 0.0  # bytes/s now (adapts between MIN_RATE and the configured rate)
    sent_to: int = 0  # end of the highest chunk sent
    clean_bytes: int = 0  # sent since the last sign of loss
    slowed_s: float = -math.inf  # when the pace was last halved


class LogService:
    """Answers LOG_* for one component. Pure: every call takes `now` (monotonic s).

    Args:
        files: the logs.
        outbox: where replies go.
        notify: sends a STATUSTEXT to one partner.
        armed: whether the vehicle is armed now.
        config: pacing.
    """

    def __init__(self, files: LogFiles, outbox: Outbox,
                 notify: Callable[[Partner, StatusText], None], armed: Callable[[], bool],
                 config: LogTransferConfig = LogTransferConfig()) -> None:
        self._files = files
        self._outbox = outbox
        self._notify = notify
        self._armed = armed
        self._config = config
        self._listings: dict[Partner, _Listing] = {}
        self._downloads: dict[Partner, _Download] = {}
        self._events: list[LogEraseRequested] = []
        self._turn = 0
        self._polled_s = 0.0

    # Requests.

    def on_request_list(self, partner: Partner, start: int, end: int, now: float) -> None:
        """LOG_REQUEST_LIST: list ids start..end (stops the partner's download)."""
        self._downloads.pop(partner, None)
        entries = tuple(self._files.logs())
        if not entries:
            self._outbox.reply(partner, mavlink.MAVLink_log_entry_message(0, 0, 0, 0, 0))
            self._listings.pop(partner, None)
            return
        self._listings[partner] = _Listing(entries, start, min(end, len(entries) - 1))
        self.poll(now)

    def on_request_data(self, partner: Partner, log_id: int, offset: int, count: int,
                        now: float) -> None:
        """LOG_REQUEST_DATA: queue [offset, offset + count) of log `log_id` for `partner`."""
        self._listings.pop(partner, None)
        entries = self._files.logs()
        if not 0 <= log_id < len(entries):
            self._end_of_log(partner, log_id, offset)
            self._notify(partner, StatusText(
                Severity.WARNING, f"Log {log_id} does not exist ({len(entries)} logs)"))
            return
        info = entries[log_id]
        download = self._downloads.get(partner)
        if download is None or download.key != info.key:
            download = _Download(log_id, info.key, info.size_bytes, last_s=now,
                                 rate=max(MIN_RATE, self._config.bytes_per_s * START_FRACTION))
            self._downloads[partner] = download
        elif offset < download.sent_to and now - download.slowed_s >= LOSS_EVENT_S:
            # Asked again for what was sent: some of it was lost. The requests for each gap
            # a client saw come together, and count as one loss.
            download.rate = max(MIN_RATE, download.rate / 2)
            download.clean_bytes = 0
            download.slowed_s = now
        download.size = max(download.size, info.size_bytes)
        if offset >= download.size:
            self._end_of_log(partner, log_id, offset)
            return
        download.ranges = _union(download.ranges, (offset, min(download.size, offset + count)))
        self.poll(now)

    def on_erase(self, partner: Partner) -> None:
        """LOG_ERASE: every log but the current one, unless armed."""
        if self._armed():
            self._notify(partner, StatusText(Severity.WARNING,
                                             "Log erase refused while armed: disarm first"))
            return
        self._listings.clear()
        self._downloads.clear()
        self._events.append(LogEraseRequested())

    def on_request_end(self, partner: Partner) -> None:
        """LOG_REQUEST_END: stop the partner's transfer."""
        self._listings.pop(partner, None)
        self._downloads.pop(partner, None)

    def forget_channel(self, channel: Hashable) -> None:
        """The channel closed: its partners' transfers end."""
        for table in (self._listings, self._downloads):
            for partner in [p for p in table if p.channel == channel]:
                del table[partner]

    def drain_events(self) -> list[LogEraseRequested]:
        """Requests for the runtime, drained."""
        events, self._events = self._events, []
        return events

    # Time.

    def next_deadline(self) -> float | None:
        """The next poll while a transfer is in progress, s."""
        if not self._listings and not self._downloads:
            return None
        return self._polled_s + self._config.period_s

    def poll(self, now: float) -> None:
        """Send what the pacing allows now."""
        self._polled_s = now
        frames = self._config.frames_per_poll - self._send_listings(self._config.frames_per_poll)
        partners = list(self._downloads)
        if not partners:
            return
        self._turn = (self._turn + 1) % len(partners)
        active = partners[self._turn:] + partners[:self._turn]
        burst = max(CHUNK, self._config.bytes_per_s * BURST_S)
        for partner in active:
            download = self._downloads[partner]
            elapsed = max(0.0, now - download.last_s)
            download.last_s = now
            download.budget = min(download.budget + elapsed * download.rate, burst)
        while frames > 0 and active:
            for partner in list(active):
                if frames <= 0:
                    break
                if self._send_chunk(partner):
                    frames -= 1
                else:
                    active.remove(partner)

    # Internals.

    def _send_listings(self, frames: int) -> int:
        sent = 0
        for partner in list(self._listings):
            listing = self._listings[partner]
            for _ in range(min(ENTRIES_PER_POLL, frames - sent)):
                if listing.next_id > listing.last_id:
                    break
                info = listing.entries[listing.next_id]
                self._outbox.reply(partner, mavlink.MAVLink_log_entry_message(
                    listing.next_id, len(listing.entries), len(listing.entries) - 1,
                    info.time_utc_s, info.size_bytes))
                listing.next_id += 1
                sent += 1
            if listing.next_id > listing.last_id:
                del self._listings[partner]
        return sent

    def _send_chunk(self, partner: Partner) -> bool:
        """One LOG_DATA for `partner` if its budget and the file allow; False when not."""
        download = self._downloads.get(partner)
        if download is None or not download.ranges or download.budget < CHUNK:
            return False
        offset, end = download.ranges[0]
        length = min(CHUNK, end - offset)
        try:
            data = self._files.read(download.key, offset, length)
        except LogGone:
            del self._downloads[partner]
            self._end_of_log(partner, download.log_id, offset)
            self._notify(partner, StatusText(
                Severity.WARNING, f"Log {download.log_id} was removed during the download"))
            return False
        if data is None:
            return False
        download.budget -= max(len(data), 1)
        download.sent_to = max(download.sent_to, offset + len(data))
        download.clean_bytes += len(data)
        if download.clean_bytes >= RATE_STEP_BYTES:
            download.clean_bytes = 0
            download.rate = min(self._config.bytes_per_s, download.rate * RATE_INCREASE)
        self._outbox.reply(partner, mavlink.MAVLink_log_data_message(
            download.log_id, offset, len(data), data.ljust(CHUNK, b"\0")))
        short = len(data) < length
        if short or offset + len(data) >= end:
            download.ranges.pop(0)
            if end >= download.size and not short and len(data) == CHUNK:
                self._end_of_log(partner, download.log_id, end)
        else:
            download.ranges[0] = (offset + len(data), end)
        if not download.ranges:
            del self._downloads[partner]
        return True

    def _end_of_log(self, partner: Partner, log_id: int, offset: int) -> None:
        """LOG_DATA of count 0: nothing at `offset` (the end of the log, or no such log)."""
        self._outbox.reply(partner, mavlink.MAVLink_log_data_message(
            log_id, offset, 0, bytes(CHUNK)))


def _union(ranges: list[tuple[int, int]], new: tuple[int, int]) -> list[tuple[int, int]]:
    """`ranges` (sorted, disjoint) with `new` merged in; at most MAX_QUEUED_RANGES, the ones
    beyond dropped (the client asks again for what it still misses)."""
    merged: list[tuple[int, int]] = []
    for start, end in sorted([*ranges, new]):
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    return merged[:MAX_QUEUED_RANGES]
