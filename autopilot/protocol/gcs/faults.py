"""Exceptions caught at the endpoint's service boundaries, each distinct one reported once.

A bug in one service (a handler, a periodic poll, a telemetry builder) must not stop the
heartbeat or the other services, and must not flood the log: the endpoint runs every such
call through `FaultLog.guard`, which catches the exception, counts it, and returns a fallback.
A fault is keyed by where it happened and the exception's type and text; the first occurrence
is reported at once (with the exception, for the runtime to log its traceback), and repeats
are reported as a count at most once per `REPEAT_REPORT_S`. At most `MAX_DISTINCT` keys are
kept (a bug that varies its message cannot grow the table without bound); beyond that, faults
are counted under one overflow key.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

REPEAT_REPORT_S = 60.0
MAX_DISTINCT = 64
_OVERFLOW = ("(other faults)", "", "")

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class FaultReport:
    """One line for the log.

    Attributes:
        where: the service call that raised, e.g. "MISSION_ITEM handler".
        error: the exception's type and text.
        count: occurrences since the previous report of this fault (1 for a first report).
        total: occurrences since start.
        exception: the exception of a first report (for its traceback), else None.
    """

    where: str
    error: str
    count: int
    total: int
    exception: BaseException | None

    @property
    def first(self) -> bool:
        """True for the first report of this fault."""
        return self.exception is not None


@dataclass(slots=True)
class _Fault:
    total: int
    unreported: int
    next_report: float


class FaultLog:
    """Counts caught exceptions and decides what to report. Pure: every call takes `now`."""

    def __init__(self) -> None:
        self._faults: dict[tuple[str, str, str], _Fault] = {}
        self._reports: list[FaultReport] = []
        self.total = 0

    def guard(self, where: str, call: Callable[[], T], fallback: T, now: float) -> T:
        """`call()`, or `fallback` when it raises (the exception is recorded)."""
        try:
            return call()
        except Exception as exc:  # the isolation boundary: any bug in a service lands here
            self.record(where, exc, now)
            return fallback

    def record(self, where: str, exc: Exception, now: float) -> None:
        """Count `exc`, raised by `where`."""
        self.total += 1
        key = (where, type(exc).__name__, str(exc))
        fault = self._faults.get(key)
        if fault is None and len(self._faults) >= MAX_DISTINCT:
            key = _OVERFLOW
            fault = self._faults.get(key)
        if fault is None:
            self._faults[key] = _Fault(total=1, unreported=0, next_report=now + REPEAT_REPORT_S)
            self._reports.append(FaultReport(key[0], _error(key), 1, 1, exc))
            return
        fault.total += 1
        fault.unreported += 1
        self._report_repeats(key, fault, now)

    def poll(self, now: float) -> None:
        """Queue the counts of repeats whose report is due."""
        for key, fault in self._faults.items():
            self._report_repeats(key, fault, now)

    def drain(self) -> list[FaultReport]:
        """Reports queued since the last call."""
        reports, self._reports = self._reports, []
        return reports

    def _report_repeats(self, key: tuple[str, str, str], fault: _Fault, now: float) -> None:
        if fault.unreported and now >= fault.next_report:
            self._reports.append(FaultReport(key[0], _error(key), fault.unreported, fault.total,
                                             None))
            fault.unreported = 0
            fault.next_report = now + REPEAT_REPORT_S


def _error(key: tuple[str, str, str]) -> str:
    return f"{key[1]}: {key[2]}" if key[1] else "various"
