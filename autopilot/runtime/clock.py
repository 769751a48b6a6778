"""Time sources of the runtime, and the process meters the PM record samples.

Everything below the runtime takes `now` as an argument (STYLE rule 1); this is where `now` comes
from. The daemon's `now` is the event loop's monotonic clock, so loop timers (`call_at`) and the
times handed to the sans-IO objects are the same numbers. Unix time is needed only to stamp
`.tlog` records and file names; it is derived from `now` by one offset taken at start, so a wall
clock step during a run cannot reorder the log.
"""

from __future__ import annotations

import asyncio
import os
import resource
import time


class LoopClock:
    """The event loop's clock (`loop.time()`, monotonic).

    Args:
        loop: the running loop.
    """

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._unix_offset_s = time.time() - loop.time()

    def now(self) -> float:
        """Monotonic time, s."""
        return self._loop.time()

    @property
    def unix_offset_s(self) -> float:
        """Unix time minus `now()`, s, taken when the clock was made."""
        return self._unix_offset_s


def process_cpu_s() -> float:
    """CPU time (user + system) this process has used, s."""
    return time.process_time()


def resident_mb() -> float:
    """Resident memory of this process now, MB (Linux `/proc/self/statm`; elsewhere the peak)."""
    try:
        with open("/proc/self/statm", "rb") as statm:
            pages = int(statm.read().split()[1])
    except (OSError, IndexError, ValueError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
