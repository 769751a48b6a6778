"""Progress of a transfer on stderr: one line rewritten in place on a terminal, or, when stderr
is a file or a pipe (a script, CI), one line per step so the lines never run together."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import TextIO

Progress = Callable[[int, int], None]
"""Called with (done, total) as a transfer goes."""


@contextlib.contextmanager
def progress_line(label: str, unit: str = "", steps: int | None = None,
                  stream: TextIO | None = None) -> Iterator[Progress]:
    """A `Progress` that shows "LABEL done/total UNIT".

    Args:
        label: what is being done, e.g. "uploading item".
        unit: after the numbers, e.g. "bytes".
        steps: off a terminal, print only when done crosses one of this many equal steps of the
            total (and at the end); None prints every call.
        stream: where (stderr by default).

    A transfer that stops half-way still ends the line on a terminal, so the error printed
    after it starts on a line of its own.
    """
    out = sys.stderr if stream is None else stream
    terminal = out.isatty()
    line_open = False
    last_step = -1
    suffix = f" {unit}" if unit else ""

    def show(done: int, total: int) -> None:
        nonlocal line_open, last_step
        text = f"{label} {done}/{total}{suffix}"
        if terminal:
            out.write(f"\r{text}")
            line_open = done != total
            if not line_open:
                out.write("\n")
        else:
            step = done * steps // total if steps is not None and total > 0 else done
            if step == last_step and done != total:
                return
            last_step = step
            out.write(text + "\n")
        out.flush()

    try:
        yield show
    finally:
        if line_open:
            out.write("\n")
            out.flush()
