"""`--no-autopilot`: the runner prints a pty path that anything can open and talk to with
McuLink, as a daemon started by hand would; the link faults it injects are what McuLink counts.
Both MCUs: the emulator and the real firmware (`--mcu firmware`).
"""

from __future__ import annotations

import os
import re
import select
from pathlib import Path

import pytest

from autopilot.link_contract import CommandFlags, PistonCommand
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.firmware_mcu import find_or_build_binary
from tests.sitl_runner.runner_process import RunnerProcess

DURATION_S = 4.0
TICKS = round(DURATION_S / 0.02)
MCUS = pytest.mark.parametrize("mcu", ["emulator", "firmware"])


def _serve(path: str, link: McuLink, timeout_s: float = 20.0) -> list[int]:
    """Open the pty like a daemon, answer every frame with a command, until end of file.

    Returns:
        The ticks of the sensor frames received.
    """
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    ticks: list[int] = []
    now = 0.0
    try:
        while True:
            readable, _, _ = select.select([fd], [], [], timeout_s)
            assert readable, f"the runner sent nothing for {timeout_s} s"
            try:
                data = os.read(fd, 4096)
            except OSError:  # EIO: the runner closed its end
                return ticks
            if not data:
                return ticks
            now += 0.001
            link.receive_data(data, now)
            for event in link.events_received():
                if isinstance(event, SensorFrameReceived):
                    ticks.append(event.frame.tick)
                    link.send_command(PistonCommand(event.frame.tick, (60.0, 60.0, 60.0, 60.0),
                                                    CommandFlags.ARMED))
            os.write(fd, link.data_to_send())
    finally:
        os.close(fd)


@MCUS
def test_pty_path_talks_mcu_link_and_faults_are_applied_and_counted(tmp_path: Path,
                                                                    mcu: str) -> None:
    if mcu == "firmware":
        find_or_build_binary()  # before the runner's wall-clock limits start
    runner = RunnerProcess("--mcu", mcu, "--no-autopilot", "--speedup", "max", "--duration",
                           f"{DURATION_S:g}", "--seed", "6", "--link-garbage", "2000",
                           "--link-drop", "0.1", "--truth", "t.csv", cwd=tmp_path)
    try:
        match = runner.read_until(r"MCU serial \(pty\): (\S+)")
        link = McuLink(timeout_s=10.0)
        ticks = _serve(match.group(1), link)
        status, out = runner.finish()
    finally:
        runner.kill()
    assert status == 0, out
    report = re.search(r"link: (\d+) frames sent, (\d+) dropped, (\d+) garbage bytes injected",
                       out)
    assert report is not None, out
    sent, dropped, garbage = (int(g) for g in report.groups())
    stats = link.stats
    # Ticks 0..TICKS each sent once (tick 0 went through: the pty was open before it was sent).
    assert sent == TICKS + 1
    assert stats.frames_received == len(ticks) == sent - dropped
    # 2000 bytes/s for 4 s: 8000 +- 4 sqrt(8000); binomial drops around 10 % of 201.
    assert abs(garbage - 8000) < 4 * 8000**0.5
    assert 5 <= dropped <= 40
    if ticks[-1] == TICKS:
        assert stats.garbage_bytes == garbage
    else:  # the last tick's frame was dropped: its garbage may be unread when the pty closes
        assert 0 <= garbage - stats.garbage_bytes < 200
    assert stats.crc_errors == 0
    lost_inside = sum(b - a - 1 for a, b in zip(ticks, ticks[1:], strict=False))
    assert stats.frames_lost == lost_inside
    assert len(set(range(TICKS + 1)) - set(ticks)) == dropped
    # Every frame delivered was answered, so the MCU accepted as many commands and its
    # watchdog (tripped at power-up only until the first command) never tripped again.
    assert f"MCU accepted {len(ticks)} commands, refused 0" in out
    assert "guard expired 0 times" in out
    # The commands were obeyed: the truth file ends with every piston near 60 mm.
    last = (tmp_path / "t.csv").read_text().strip().splitlines()[-1].split(",")
    assert [round(float(x)) for x in last[-4:]] == [60, 60, 60, 60]


def _frames(fd: int, link: McuLink, count: int, timeout_s: float = 20.0) -> list[int]:
    """Answer sensor frames on fd until at least `count` came; return their ticks."""
    ticks: list[int] = []
    now = 0.0
    while len(ticks) < count:
        readable, _, _ = select.select([fd], [], [], timeout_s)
        assert readable, f"the runner sent nothing for {timeout_s} s"
        now += 0.001
        link.receive_data(os.read(fd, 4096), now)
        for event in link.events_received():
            if isinstance(event, SensorFrameReceived):
                ticks.append(event.frame.tick)
                link.send_command(PistonCommand(event.frame.tick, (50.0,) * 4,
                                                CommandFlags.ARMED))
        os.write(fd, link.data_to_send())
    return ticks


@MCUS
def test_real_time_run_survives_the_daemon_closing_and_reopening_the_pty(tmp_path: Path,
                                                                         mcu: str) -> None:
    if mcu == "firmware":
        find_or_build_binary()  # before the runner's wall-clock limits start
    runner = RunnerProcess("--mcu", mcu, "--no-autopilot", "--speedup", "4", "--duration", "4",
                           cwd=tmp_path)
    try:
        path = runner.read_until(r"MCU serial \(pty\): (\S+)").group(1)
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        first = _frames(fd, McuLink(timeout_s=10.0), 20)
        os.close(fd)
        runner.read_until(r"was closed by the daemon; the MCU goes on ticking")
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        try:
            runner.read_until(r"opened again")
            second = _frames(fd, McuLink(timeout_s=10.0), 20)
        finally:
            os.close(fd)
        status, out = runner.finish()
    finally:
        runner.kill()
    assert status == 0, out
    assert first == list(range(len(first)))
    # The MCU went on ticking while nobody listened; what the pty kept for the next opener
    # (plain os.open does not flush, pyserial would) follows on from where the first stopped.
    assert second[0] > first[-1]
    assert second == list(range(second[0], second[0] + len(second)))
