"""The MCU's serial device in the event loop: bytes in on readiness, bytes out without blocking.

Choice (STYLE "open decisions"): `loop.add_reader(fd)` on the pyserial port's file descriptor,
not a reader thread with `call_soon_threadsafe`. With add_reader the bytes of a sensor frame are
handled in the same loop iteration in which the descriptor became readable, so the control tick
runs with no cross-thread hand-off (a thread wakes the loop through its self-pipe and then waits
for the GIL: extra, variable latency on the one path with a budget); there is no thread to stop
on shutdown or on a reconnect; and one read per wake-up (at most READ_CHUNK bytes) bounds the
work a burst can queue ahead of other callbacks. The cost is POSIX only, which the vehicle
computer (Linux) and SITL (a pty) are. pyserial still opens and configures the port (baud, raw
mode, exclusive lock); reads and writes go straight to the non-blocking descriptor.

When the device goes away (USB unplug: EIO or end-of-file on read; a pty whose other end
closed), the port is closed and reopened by path with exponential backoff until it returns. The
MCU link's own timeout notices the silence meanwhile; this class only reports the transitions.
Writes never block: a command the kernel cannot take at once is dropped and counted, because the
next tick brings a fresh one within 20 ms and a late command is worth less than a current one.
"""

from __future__ import annotations

import asyncio
import logging
import os
from collections.abc import Callable

import serial

from autopilot.runtime.config import SerialSpec

logger = logging.getLogger(__name__)

READ_CHUNK = 4096
BACKOFF_FIRST_S = 0.05
BACKOFF_MAX_S = 2.0


class SerialLink:
    """One serial device, kept open across unplugs.

    Args:
        spec: device path and baud rate.
        on_data: called with (bytes, monotonic arrival time in s) for every read.
        on_connected: called with True when the port opens and False when it is lost.
    """

    def __init__(self, spec: SerialSpec, on_data: Callable[[bytes, float], None],
                 on_connected: Callable[[bool], None] = lambda up: None) -> None:
        self._spec = spec
        self._on_data = on_data
        self._on_connected = on_connected
        self._port: serial.Serial | None = None
        self._fd: int | None = None
        self._lost: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.opens = 0
        self.open_failures = 0
        self.bytes_read = 0
        self.bytes_written = 0
        self.bytes_dropped = 0

    @property
    def connected(self) -> bool:
        """True while the port is open."""
        return self._fd is not None

    def write(self, data: bytes) -> None:
        """Write without blocking; what the kernel does not take now is dropped and counted."""
        if not data:
            return
        if self._fd is None:
            self.bytes_dropped += len(data)
            return
        try:
            written = os.write(self._fd, data)
        except BlockingIOError:
            written = 0
        except OSError as err:
            logger.warning("serial write to %s failed: %s", self._spec.device, err)
            self.bytes_dropped += len(data)
            self._close()
            return
        self.bytes_written += written
        self.bytes_dropped += len(data) - written

    async def run(self) -> None:
        """Keep the port open, reconnecting with backoff when it is lost, until cancelled.

        Cancellation closes the port (no thread is involved, so it is safe at any await).
        """
        self._loop = asyncio.get_running_loop()
        backoff_s = BACKOFF_FIRST_S
        reported_failure = False
        try:
            while True:
                try:
                    self._open()
                except (serial.SerialException, OSError) as err:
                    self.open_failures += 1
                    if not reported_failure:
                        logger.warning("cannot open %s (%s); retrying", self._spec.device, err)
                        reported_failure = True
                    await asyncio.sleep(backoff_s)
                    backoff_s = min(2.0 * backoff_s, BACKOFF_MAX_S)
                    continue
                backoff_s = BACKOFF_FIRST_S
                reported_failure = False
                assert self._lost is not None
                await self._lost.wait()
        finally:
            self._close()

    def _open(self) -> None:
        port = serial.Serial(self._spec.device, self._spec.baud, timeout=0, write_timeout=0,
                             exclusive=True)
        assert self._loop is not None
        self._port = port
        self._fd = port.fileno()
        self._lost = asyncio.Event()
        self._loop.add_reader(self._fd, self._on_readable)
        self.opens += 1
        logger.info("serial %s open at %d baud", self._spec.device, self._spec.baud)
        self._on_connected(True)

    def _on_readable(self) -> None:
        assert self._loop is not None and self._fd is not None
        now = self._loop.time()
        try:
            data = os.read(self._fd, READ_CHUNK)
        except BlockingIOError:
            return
        except OSError as err:
            logger.warning("serial %s lost: %s", self._spec.device, err)
            self._close()
            return
        if not data:
            logger.warning("serial %s lost: end of file", self._spec.device)
            self._close()
            return
        self.bytes_read += len(data)
        self._on_data(data, now)

    def _close(self) -> None:
        if self._fd is None:
            return
        assert self._loop is not None and self._port is not None
        self._loop.remove_reader(self._fd)
        try:
            self._port.close()
        except (serial.SerialException, OSError) as err:
            logger.debug("closing %s: %s", self._spec.device, err)
        self._port = None
        self._fd = None
        if self._lost is not None:
            self._lost.set()
        self._on_connected(False)

