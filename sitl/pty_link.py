"""The MCU's end of a real pseudo-terminal, in the event loop.

`PtyLink.open()` makes a pty pair in raw mode (no echo, no line editing, 8-bit clean: what a
USB CDC serial device is) and keeps only the master; the slave's path (`/dev/pts/N`) is what the
daemon opens, exactly as it would open /dev/ttyACM0. Holding no slave descriptor ourselves lets
the master tell whether anyone has the slave open: while nobody does, the master polls with
POLLHUP. The raw settings stay on the terminal while the master is open, so a process that
opens the path later (pyserial, or a test with plain `os.open`) gets a raw line.

Writes never block: bytes the kernel will not take (nobody is reading and the pty's buffer is
full) are dropped and counted, as a USB serial device drops data no host reads. Reads arrive in
a callback through `loop.add_reader`; when the far end closes (the daemon stopped or died) the
reader is removed and `peer_closed` is set.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import select
import tty
from collections.abc import Callable

READ_CHUNK = 4096
PEER_POLL_S = 0.02
"""How often the master is checked for the slave being opened, while waiting for it (s)."""


class PtyLink:
    """The master side of a raw pty. Create with `PtyLink.open()`; close with `close()`."""

    def __init__(self, master_fd: int, slave_path: str) -> None:
        """Wrap an open pty master (use `open()` to make one).

        Args:
            master_fd: the master's descriptor, non-blocking.
            slave_path: the slave's device path.
        """
        self._fd = master_fd
        self.path = slave_path
        self.bytes_written = 0
        self.bytes_read = 0
        self.bytes_dropped = 0
        self.peer_closed = asyncio.Event()
        self._loop: asyncio.AbstractEventLoop | None = None

    @classmethod
    def open(cls) -> PtyLink:
        """Make a raw pty pair and keep its master.

        Raises:
            OSError: the system has no free pty.
        """
        master, slave = os.openpty()
        try:
            tty.setraw(slave)
            path = os.ttyname(slave)
        finally:
            os.close(slave)
        os.set_blocking(master, False)
        return cls(master, path)

    def peer_present(self) -> bool:
        """True if some process has the slave open (the master is not hung up)."""
        poller = select.poll()
        poller.register(self._fd, select.POLLIN)
        return not any(event & select.POLLHUP for _, event in poller.poll(0))

    async def wait_for_peer(self, timeout_s: float | None = None) -> bool:
        """Wait until some process opens the slave.

        Checks every PEER_POLL_S: the kernel reports the opening of a pty's slave by clearing
        the master's hang-up condition, which no readiness callback announces.

        Args:
            timeout_s: give up after this long (wall-clock s); None waits for ever.

        Returns:
            True once the slave is open, False after the timeout.
        """
        loop = asyncio.get_running_loop()
        deadline = None if timeout_s is None else loop.time() + timeout_s
        while not self.peer_present():
            if deadline is not None and loop.time() >= deadline:
                return False
            await asyncio.sleep(PEER_POLL_S)
        return True

    def start_reading(self, on_data: Callable[[bytes], None],
                      on_closed: Callable[[], None] = lambda: None) -> None:
        """Hand every read to on_data from now on (call once the peer is present); call
        on_closed when the far end closes (reading stops then; call again to resume)."""
        loop = asyncio.get_running_loop()
        self._loop = loop
        self.peer_closed.clear()

        def readable() -> None:
            try:
                data = os.read(self._fd, READ_CHUNK)
            except BlockingIOError:
                return
            except OSError:  # EIO: every slave descriptor closed
                data = b""
            if not data:
                loop.remove_reader(self._fd)
                self.peer_closed.set()
                on_closed()
                return
            self.bytes_read += len(data)
            on_data(data)

        loop.add_reader(self._fd, readable)

    def write(self, data: bytes) -> None:
        """Write without blocking; what the kernel does not take is dropped and counted."""
        if not data:
            return
        try:
            written = os.write(self._fd, data)
        except (BlockingIOError, OSError):
            written = 0
        self.bytes_written += written
        self.bytes_dropped += len(data) - written

    def close(self) -> None:
        """Stop reading and close the master (the slave's readers then see end of file).
        Closing again does nothing (the descriptor's number may belong to another file by
        then)."""
        if self._fd < 0:
            return
        if self._loop is not None:
            self._loop.remove_reader(self._fd)
            self._loop = None
        with contextlib.suppress(OSError):
            os.close(self._fd)
        self._fd = -1
