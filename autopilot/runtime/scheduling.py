"""Real-time scheduling of the daemon (`--realtime PRIORITY`), as ArduPilot's Linux boards run
their main loop.

Under the kernel's default policy a busy machine delays the daemon's reader callback by tens of
milliseconds (docs/benchmarks.md: late ticks under load are the scheduler's, not the daemon's
work). SCHED_FIFO at a modest priority lets the tick run as soon as the MCU's frame arrives,
ahead of every normal process; the kernel's real-time throttling (95 % of each second by
default) still leaves the rest of the machine a share should the daemon ever spin.

It needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least the priority (systemd's LimitRTPRIO=,
as deploy/reefglider-autopilot.service sets). When the kernel refuses, the daemon says why and
runs at normal priority: a vehicle that cannot have real time still flies.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

logger = logging.getLogger(__name__)

Setter = Callable[[int, int, os.sched_param], None]


def request_realtime(priority: int, setter: Setter | None = None) -> str | None:
    """Put this process's thread (and the threads it starts later) on SCHED_FIFO at `priority`.

    Args:
        priority: 1..99 (`config.parse_realtime_priority`).
        setter: `os.sched_setscheduler`, or a stand-in for tests.

    Returns:
        None when the policy took effect, else why not (also logged as a WARNING).
    """
    set_scheduler = os.sched_setscheduler if setter is None else setter
    try:
        set_scheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        reason = (f"real-time priority {priority} refused: needs CAP_SYS_NICE or "
                  f"LimitRTPRIO={priority} (systemd); running at normal priority")
    except OSError as err:
        reason = f"real-time priority {priority} not available ({err}); running at normal priority"
    else:
        logger.info("SCHED_FIFO, priority %d", priority)
        return None
    logger.warning("%s", reason)
    return reason
