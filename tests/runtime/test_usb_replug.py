"""USB unplug and replug as udev does it: the device node (a symlink to a pty, as
/dev/serial/by-id/... is) vanishes, the daemon's reopen attempts fail while it is gone, and a new
device appears under the same name. The real daemon (in this process) finds it again, answers
every frame, and says so in its log and to the ground station; the MCU-link failsafe acts while
the link is gone and clears when it is back."""

from __future__ import annotations

import asyncio
import logging
import socket
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.runtime.clock import LoopClock
from autopilot.runtime.daemon import Outcome
from tests.runtime.helpers import PtyPeer
from tests.runtime.test_daemon_inprocess import _config, _daemon, _Mcu, _until

REPLUGS = 3


def _texts(sock: socket.socket, mav: mavlink.MAVLink, into: list[str]) -> None:
    while True:
        try:
            data = sock.recv(65536)
        except BlockingIOError:
            return
        into.extend(m.text for m in mav.parse_buffer(data) or []
                    if m.get_type() == "STATUSTEXT")


def test_the_device_node_vanishes_and_returns_and_the_daemon_finds_it(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="autopilot")

    async def scenario() -> tuple[list[str], list[int], int]:
        loop = asyncio.get_running_loop()
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.bind(("127.0.0.1", 0))
        gcs.setblocking(False)
        mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        mav.robust_parsing = True
        config = _config(tmp_path, f"udpout:127.0.0.1:{gcs.getsockname()[1]}")
        daemon = _daemon(config, LoopClock(loop))
        node = tmp_path / "ttyMCU"
        mcu = _Mcu(node)
        texts: list[str] = []
        failed_opens: list[int] = []
        async with asyncio.TaskGroup() as group:
            run = group.create_task(daemon.run())
            await _until(lambda: daemon.serial.connected)
            for _ in range(20):
                await mcu.tick()
            for replug in range(REPLUGS):
                mcu.peer.close()  # unplugged: reads fail ...
                node.unlink()  # ... and udev removes the node
                await _until(lambda: not daemon.serial.connected)
                before = daemon.serial.open_failures
                await _until(lambda b=before: daemon.serial.open_failures >= b + 2)
                failed_opens.append(daemon.serial.open_failures - before)
                await _until(lambda: not daemon.autopilot.status().mcu_link_up, timeout_s=2.0)
                assert "MCU_LINK" in daemon.autopilot.status().failsafes
                mcu.peer = PtyPeer(node)  # plugged back: a new device behind the same name
                await _until(lambda r=replug: daemon.serial.opens == r + 2)
                for _ in range(20):
                    await mcu.tick()
                assert daemon.autopilot.status().mcu_link_up
                assert "MCU_LINK" not in daemon.autopilot.status().failsafes
                _texts(gcs, mav, texts)
            await asyncio.sleep(0.2)  # the endpoint's last STATUSTEXTs
            _texts(gcs, mav, texts)
            daemon.request_stop()
        assert run.result() is Outcome.STOP
        gcs.close()
        mcu.peer.close()
        return texts, failed_opens, len(mcu.answered) - mcu.tick_number

    texts, failed_opens, unanswered = asyncio.run(asyncio.wait_for(scenario(), 60.0))
    print(f"\nUSB replug: {REPLUGS} unplug/replug cycles, {sum(failed_opens)} failed reopen "
          f"attempts while the node was gone, every frame answered")
    assert unanswered == 0
    assert texts.count("MCU serial lost, reconnecting") == REPLUGS
    assert texts.count("MCU serial reconnected") == REPLUGS
    assert sum(t.startswith("Failsafe: MCU link lost") for t in texts) == REPLUGS
    assert texts.count("Failsafe cleared: MCU link lost") == REPLUGS
    logged = caplog.text
    assert logged.count("MCU serial") >= 2 * REPLUGS and "back after" in logged
