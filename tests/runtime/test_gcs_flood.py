"""A ground-station flood on the real daemon, short version (bench/gcs_flood.py is the long one,
on SITL): 20 packets per MCU frame (1000 per second at 50 Hz) of valid requests, malformed
frames and random bytes, from four addresses at once on a udpin endpoint, while the MCU on the
pty is answered frame by frame; then a fresh ground station is answered."""

from __future__ import annotations

import asyncio
import random
import socket
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.runtime.clock import LoopClock
from autopilot.runtime.daemon import Outcome
from autopilot.runtime.gcs_transport import UdpIn
from tests.runtime.test_daemon_inprocess import _config, _daemon, _Mcu, _until

TICKS = 60
PER_TICK = 20
ATTEMPTS = 20


def _packets(rng: random.Random, mav: mavlink.MAVLink) -> list[bytes]:
    packets = []
    for _ in range(PER_TICK):
        mav.srcSystem = rng.randrange(2, 256)
        message = rng.choice([
            mavlink.MAVLink_param_request_read_message(1, 1, b"MAX_DEPTH", -1),
            mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                                 148, 0, 0, 0, 0, 0, 0),
            mavlink.MAVLink_mission_request_list_message(1, 1, 0),
            mavlink.MAVLink_timesync_message(0, rng.randrange(2**40)),
        ])
        frame = bytearray(message.pack(mav))
        kind = rng.randrange(3)
        if kind == 1:
            frame[rng.randrange(1, len(frame))] ^= rng.randrange(1, 256)
        packets.append(rng.randbytes(rng.randrange(1, 280)) if kind == 2 else bytes(frame))
    return packets


async def _asks_and_is_answered(address: tuple[str, int]) -> bool:
    """A fresh ground station asks for MAX_DEPTH, again every 0.25 s as a real one would (a
    datagram may be lost in a full socket buffer), and gets PARAM_VALUE."""
    loop = asyncio.get_running_loop()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    try:
        for _ in range(ATTEMPTS):
            sock.sendto(bytes(mavlink.MAVLink_param_request_read_message(
                1, 1, b"MAX_DEPTH", -1).pack(mav)), address)
            try:
                while True:
                    data = await asyncio.wait_for(loop.sock_recv(sock, 65536), 0.25)
                    if any(m.get_type() == "PARAM_VALUE" for m in mav.parse_buffer(data) or []):
                        return True
            except TimeoutError:
                continue
        return False
    finally:
        sock.close()


def test_flood_of_valid_malformed_and_random_packets(tmp_path: Path) -> None:
    async def scenario() -> None:
        rng = random.Random(14)
        mcu = _Mcu(tmp_path / "ttyMCU")
        daemon = _daemon(_config(tmp_path), LoopClock(asyncio.get_running_loop()))
        floods = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(4)]
        for sock in floods:
            sock.setblocking(False)
        async with asyncio.TaskGroup() as group:
            run = group.create_task(daemon.run())
            await _until(lambda: daemon.serial.connected)
            (transport,) = daemon.transports
            assert isinstance(transport, UdpIn)
            mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=190)
            sent = 0
            for _ in range(TICKS):
                for packet in _packets(rng, mav):
                    try:
                        floods[rng.randrange(len(floods))].sendto(packet, transport.local_address)
                        sent += 1
                    except BlockingIOError:
                        pass
                await mcu.tick()
            answered = await _asks_and_is_answered(transport.local_address)
            daemon.request_stop()
        assert run.result() is Outcome.STOP
        summary = daemon.perf.summary()
        print(f"flood: {sent} packets over {TICKS} frames; ticks {summary.ticks}, missed "
              f"{summary.missed_ticks}, late {summary.late_ticks}, gcs faults {daemon.gcs_errors}")
        assert answered
        assert sent > TICKS * PER_TICK * 0.9
        assert mcu.answered == list(range(TICKS))  # every frame answered, in order
        assert summary.missed_ticks == 0 and daemon.gcs_errors == 0
        for sock in floods:
            sock.close()
        mcu.peer.close()

    asyncio.run(asyncio.wait_for(scenario(), 120.0))
