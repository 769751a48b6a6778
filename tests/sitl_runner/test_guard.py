"""Lockstep's guard, in process: a daemon that stops answering does not hang the run; each
unanswered tick is counted, and the MCU watchdog surfaces the vehicle 25 ticks later."""

from __future__ import annotations

import asyncio
import os
import re
from pathlib import Path

import numpy as np

from autopilot.link_contract import CommandFlags, PistonCommand
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.runner import DaemonChoice, RunnerConfig, run
from sitl.truth import TRUTH_COLUMNS

ANSWERED = 10  # ticks 0..9 get a command, then silence
TICKS = 60


async def _silent_daemon(config: RunnerConfig) -> tuple[int, list[str]]:
    said: list[str] = []
    loop = asyncio.get_running_loop()
    pty_path: asyncio.Future[str] = loop.create_future()

    def say(line: str) -> None:
        said.append(line)
        match = re.search(r"MCU serial \(pty\): (\S+)", line)
        if match and not pty_path.done():
            pty_path.set_result(match.group(1))

    runner = asyncio.create_task(run(config, say))
    fd = os.open(await asyncio.wait_for(pty_path, 10.0), os.O_RDWR | os.O_NOCTTY)
    link = McuLink(timeout_s=10.0)

    def readable() -> None:
        try:
            data = os.read(fd, 4096)
        except OSError:
            loop.remove_reader(fd)
            return
        link.receive_data(data, loop.time())
        for event in link.events_received():
            if isinstance(event, SensorFrameReceived) and event.frame.tick < ANSWERED:
                link.send_command(PistonCommand(event.frame.tick, (50.0,) * 4,
                                                CommandFlags.ARMED))
        os.write(fd, link.data_to_send())

    loop.add_reader(fd, readable)
    try:
        status = await asyncio.wait_for(runner, 30.0)
    finally:
        loop.remove_reader(fd)
        os.close(fd)
    return status, said


def test_unanswered_ticks_proceed_after_the_guard_and_the_watchdog_surfaces(
        tmp_path: Path) -> None:
    config = RunnerConfig(speedup=None, duration_s=TICKS * 0.02, daemon=DaemonChoice.BY_HAND,
                          truth_file=tmp_path / "t.csv", lockstep_guard_s=0.01)
    status, said = asyncio.run(_silent_daemon(config))
    assert status == 0, said
    report = "\n".join(said)
    # Ticks 10..60 went unanswered (tick 60's frame too: the run waits for it before it ends).
    assert f"guard expired {TICKS + 1 - ANSWERED} times" in report
    assert f"MCU accepted {ANSWERED} commands" in report
    assert "watchdog trips 1" in report
    rows = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    fl = rows[:, TRUTH_COLUMNS.index("piston_fl_mm")]
    # The last command (tick 9, 0.18 s) held 50 mm; the watchdog trips 0.5 s later, at tick 34,
    # and drives every piston out: the rods leave 50 mm only after that.
    trip = 9 + 25
    np.testing.assert_allclose(fl[: trip + 1], 50.0, atol=0.2)
    assert fl[-1] > fl[trip] + 0.5
