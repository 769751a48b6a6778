"""Both ends of the MCU link through a real pseudo-terminal, with faults injected on the wire.

The MCU emulator writes to the pty master, the daemon's McuLink reads the slave (as it would read
/dev/ttyACM0) and answers through it. On the way, a seeded plan drops transmissions, corrupts a
checksum byte, or splices garbage in front. Every counter on both ends is then checked against
what the plan injected.
"""

from __future__ import annotations

import itertools
import random
from dataclasses import dataclass

import pytest

from autopilot.link_contract import CommandFlags, McuStatus, PistonCommand
from autopilot.protocol.mcu_link import (
    CrcError,
    GarbageBytes,
    McuEvent,
    SensorFrameReceived,
    TickGap,
)
from tests.helpers import MAGIC_BYTES, TICK_S, LinkPair, RawPty, Wire, comparable, feed, make_frame

N_TICKS = 150
TARGETS_MM = (40.0, 45.0, 55.0, 60.0)
HEARTBEAT_LEN = 21  # MAVLink 2 HEARTBEAT: 12 bytes of framing + 9 of payload


@dataclass(frozen=True)
class Fault:
    drop: bool = False
    corrupt: bool = False
    garbage: bytes = b""


def plan(rng: random.Random, transmission: bytes, last_frame_len: int, clean: bool) -> Fault:
    """A fault for one transmission. Corruption flips the last frame's final checksum byte, and
    only where the rest of that frame holds no start marker (so the rescan after the failed
    checksum finds exactly one bad candidate); garbage holds no start marker either."""
    if clean:
        return Fault()
    roll = rng.random()
    if roll < 0.08:
        return Fault(drop=True)
    if roll < 0.16 and not set(transmission[-last_frame_len + 1 :]) & MAGIC_BYTES:
        return Fault(corrupt=True)
    if roll < 0.30:
        size = rng.randint(1, 40)
        return Fault(garbage=bytes(rng.choice(range(0xFD)) for _ in range(size)))
    return Fault()


def carry(wire: Wire, data: bytes, fault: Fault) -> bytes:
    return wire.carry(
        data, drop=fault.drop, corrupt_index=-1 if fault.corrupt else None, garbage=fault.garbage
    )


def runs(delivered: list[bool]) -> int:
    """Number of maximal runs of False (each is one gap the receiver sees)."""
    return sum(1 for i, ok in enumerate(delivered) if not ok and (i == 0 or delivered[i - 1]))


@pytest.mark.parametrize("bytewise", [False, True], ids=["one-chunk", "byte-by-byte"])
def test_faults_through_a_real_pty_are_counted_exactly(bytewise: bool) -> None:
    rng = random.Random(20261212)
    pair = LinkPair()
    faults: dict[int, Fault] = {}
    frame_len: dict[int, int] = {}
    up_ok: list[bool] = []  # per message sent up, in order: did it arrive intact?
    events: list[McuEvent] = []
    stream = bytearray()
    with RawPty() as pty:
        for tick in range(N_TICKS):
            pair.mcu.effective_targets(tick * TICK_S)
            data = pair.mcu_sends(tick)
            has_heartbeat = tick % 50 == 0
            frame_len[tick] = len(data) - (HEARTBEAT_LEN if has_heartbeat else 0)
            fault = plan(rng, data, frame_len[tick], clean=tick in (0, N_TICKS - 1))
            faults[tick] = fault
            if has_heartbeat:
                up_ok.append(not fault.drop)
            up_ok.append(not (fault.drop or fault.corrupt))
            arrived = carry(pair.up, data, fault)
            if bytewise:
                feed(pair.link, pty.mcu_to_host(arrived), tick * TICK_S, bytewise=True)
                events += pair.link.events_received()
            else:
                stream += arrived
        if not bytewise:
            feed(pair.link, pty.mcu_to_host(bytes(stream)), N_TICKS * TICK_S, bytewise=False)
            events = pair.link.events_received()

        # Every frame that got through was decoded, exactly as sent (watchdog bit aside).
        intact = [t for t, f in faults.items() if not (f.drop or f.corrupt)]
        received = [e.frame for e in events if isinstance(e, SensorFrameReceived)]
        assert [f.tick for f in received] == intact
        for frame in received:
            status = McuStatus(frame.status & ~McuStatus.WATCHDOG_SURFACING)
            assert comparable(frame) == comparable(make_frame(frame.tick, status=frame.status))
            assert status == McuStatus.NONE

        corrupted = [t for t, f in faults.items() if f.corrupt]
        dropped = [t for t, f in faults.items() if f.drop]
        assert corrupted and dropped  # the plan did inject both
        heartbeats = sum(1 for t, f in faults.items() if t % 50 == 0 and not f.drop)
        garbage = sum(len(f.garbage) for f in faults.values())
        garbage += sum(frame_len[t] for t in corrupted)  # a failed frame is garbage too
        lost = len(corrupted) + len(dropped)
        stats = pair.link.stats
        assert stats.frames_received == len(intact) == N_TICKS - lost
        assert stats.crc_errors == len(corrupted)
        assert stats.garbage_bytes == garbage
        assert stats.frames_lost == lost
        assert stats.sequence_gaps == runs(up_ok)
        assert stats.other_messages == heartbeats
        gaps = [e for e in events if isinstance(e, TickGap)]
        assert len(gaps) == runs([t in intact for t in range(N_TICKS)])
        assert sum(e.got - e.expected for e in gaps) == lost
        assert sum(e.count for e in events if isinstance(e, CrcError)) == len(corrupted)
        assert sum(e.count for e in events if isinstance(e, GarbageBytes)) == garbage

        # The daemon answers every frame; the commands go down the same pty, with faults.
        for frame in received:
            pair.link.send_command(PistonCommand(frame.tick, TARGETS_MM, CommandFlags.ARMED))
        assert pair.link.stats.commands_sent == len(received)
        check_commands_down(pair, pty, rng, [f.tick for f in received], bytewise)


def check_commands_down(
    pair: LinkPair, pty: RawPty, rng: random.Random, ticks: list[int], bytewise: bool
) -> None:
    """Send the daemon's queued commands (one per tick in ticks) to the MCU with faults."""
    accepted: list[int] = []
    corrupted = 0
    stream = bytearray()
    now = N_TICKS * TICK_S
    for tick, frame in zip(ticks, split_frames(pair.link.data_to_send()), strict=True):
        fault = plan(rng, frame, len(frame), clean=tick == ticks[-1])
        corrupted += int(fault.corrupt)
        if not (fault.drop or fault.corrupt):
            accepted.append(tick)
        arrived = carry(pair.down, frame, fault)
        if bytewise:
            feed(pair.mcu, pty.host_to_mcu(arrived), now, bytewise=True)
        else:
            stream += arrived
    if not bytewise:
        feed(pair.mcu, pty.host_to_mcu(bytes(stream)), now, bytewise=False)
    stats = pair.mcu.stats
    assert corrupted and pair.down.log.dropped
    assert stats.frames_received == len(accepted)
    assert stats.frames_rejected == 0
    assert stats.crc_errors == corrupted
    assert stats.frames_lost == sum(b - a - 1 for a, b in itertools.pairwise(accepted))
    assert stats.frames_sent == N_TICKS
    last = pair.mcu.last_command()
    assert last is not None and last.tick == ticks[-1]
    assert pair.mcu.effective_targets(now) == (TARGETS_MM, CommandFlags.ARMED, False)


def split_frames(data: bytes) -> list[bytes]:
    """A MAVLink 2 stream (unsigned) cut into its frames: 12 bytes of framing + payload."""
    frames = []
    index = 0
    while index < len(data):
        length = 12 + data[index + 1]
        frames.append(data[index : index + length])
        index += length
    return frames
