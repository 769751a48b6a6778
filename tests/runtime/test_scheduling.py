"""`--realtime`: the daemon asks for SCHED_FIFO, and when the kernel refuses it says why and goes
on at normal priority."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.runtime.scheduling import request_realtime

ROOT = Path(__file__).resolve().parents[2]


def test_the_policy_asked_for_is_fifo_at_the_priority() -> None:
    calls: list[tuple[int, int, int]] = []

    def setter(pid: int, policy: int, param: os.sched_param) -> None:
        calls.append((pid, policy, param.sched_priority))

    assert request_realtime(12, setter) is None
    assert calls == [(0, os.SCHED_FIFO, 12)]


def test_a_refusal_is_logged_with_what_would_allow_it(caplog: pytest.LogCaptureFixture) -> None:
    def refuse(pid: int, policy: int, param: os.sched_param) -> None:
        raise PermissionError(1, "Operation not permitted")

    with caplog.at_level(logging.WARNING, logger="autopilot.runtime.scheduling"):
        reason = request_realtime(20, refuse)
    assert reason is not None and "CAP_SYS_NICE" in reason and "LimitRTPRIO=20" in reason
    assert "normal priority" in caplog.text


def test_the_kernel_applies_it_or_the_refusal_says_so() -> None:
    code = ("import os; from autopilot.runtime.scheduling import request_realtime; "
            "reason = request_realtime(3); "
            "print(os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority, "
            "reason)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    fifo, priority, reason = done.stdout.split(maxsplit=2)
    if reason.strip() == "None":
        assert (fifo, priority) == ("True", "3")
    else:
        assert fifo == "False" and "refused" in reason
