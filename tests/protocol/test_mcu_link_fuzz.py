"""h11's fuzz invariant for both ends of the MCU link: remote garbage never raises.

Random bytes, and valid streams with random corruption, fed in random chunks. Beyond "nothing
raises": every byte is accounted for (in a valid frame, counted as garbage, or still pending),
and every frame that arrived intact is decoded, exactly as sent.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.link_contract import CommandFlags, PistonCommand
from autopilot.protocol.dialect import reefglider_mcu
from autopilot.protocol.mavlink_codec import MavlinkCodec
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.mcu_emulator import McuEmulator
from tests.helpers import comparable, make_frame

FUZZ = settings(
    max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
IDLE_LINE = bytes(300)  # zeros after the stream: completes any candidate frame still pending


def chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    """data cut at the given positions (taken modulo its length)."""
    points = sorted({c % (len(data) + 1) for c in cuts} | {0, len(data)})
    return [data[a:b] for a, b in zip(points, points[1:], strict=False)]


@FUZZ
@given(data=st.binary(max_size=2000), cuts=st.lists(st.integers(0, 4000), max_size=20))
def test_random_bytes_never_raise_at_the_daemon(data: bytes, cuts: list[int]) -> None:
    link = McuLink()
    now = 0.0
    for piece in chunked(data, cuts):
        link.receive_data(piece, now)
        link.handle_timer(now)
        now += 0.01
    events = link.events_received()
    assert len([e for e in events if isinstance(e, SensorFrameReceived)]) == (
        link.stats.frames_received
    )


@FUZZ
@given(data=st.binary(max_size=2000), cuts=st.lists(st.integers(0, 4000), max_size=20))
def test_codec_accounts_for_every_byte(data: bytes, cuts: list[int]) -> None:
    codec = MavlinkCodec(reefglider_mcu, system_id=1, component_id=1)
    valid = garbage = 0
    for piece in chunked(data, cuts):
        result = codec.parse(piece)
        valid += sum(len(m.get_msgbuf()) for m in result.messages)
        garbage += result.garbage_bytes
    assert valid + garbage + codec.pending_bytes == len(data)


@FUZZ
@given(data=st.binary(max_size=2000), cuts=st.lists(st.integers(0, 4000), max_size=20))
def test_random_bytes_never_raise_at_the_mcu(data: bytes, cuts: list[int]) -> None:
    mcu = McuEmulator()
    now = 0.0
    for piece in chunked(data, cuts):
        mcu.receive_data(piece, now)
        now += 0.01
    targets, flags, watchdog = mcu.effective_targets(now)
    assert watchdog and targets == (100.0, 100.0, 100.0, 100.0) and flags == CommandFlags.NONE


def sensor_stream(n: int) -> list[bytes]:
    mcu = McuEmulator()
    out = []
    for tick in range(1, n + 1):  # from tick 1: no HEARTBEAT, one frame per transmission
        mcu.send_sensor_frame(make_frame(tick))
        out.append(mcu.data_to_send())
    return out


corruption = st.tuples(
    st.sampled_from(["keep", "drop", "flip", "insert", "delete"]),
    st.integers(0, 200),
    st.integers(0, 255),
)


@FUZZ
@given(
    ops=st.lists(corruption, min_size=1, max_size=25),
    cuts=st.lists(st.integers(0, 4000), max_size=30),
)
def test_corrupted_valid_streams_decode_every_intact_frame(
    ops: list[tuple[str, int, int]], cuts: list[int]
) -> None:
    frames = sensor_stream(len(ops))
    stream = bytearray()
    intact: list[int] = []
    for tick, (frame, (op, index, value)) in enumerate(zip(frames, ops, strict=True), start=1):
        body = bytearray(frame)
        at = index % len(body)
        if op == "keep":
            intact.append(tick)
        elif op == "flip":
            body[at] ^= value or 1
        elif op == "insert":
            body.insert(at, value)
        elif op == "delete":
            del body[at]
        if op != "drop":
            stream += body
    stream += IDLE_LINE
    link = McuLink()
    for piece in chunked(bytes(stream), cuts):
        link.receive_data(piece, 0.0)
    received = [e.frame for e in link.events_received() if isinstance(e, SensorFrameReceived)]
    # Intact frames all decode; a corrupted frame may still decode if the corruption missed it
    # (an insert at its very end lands between frames): it must then equal what was sent.
    assert set(intact) <= {f.tick for f in received}
    for frame in received:
        assert comparable(frame) == comparable(make_frame(frame.tick, status=frame.status))
    stats = link.stats
    valid = sum(len(frames[f.tick - 1]) for f in received)
    assert valid + stats.garbage_bytes == len(stream)  # the idle line left nothing pending


@FUZZ
@given(
    ops=st.lists(st.tuples(st.booleans(), st.integers(0, 40), st.integers(1, 255)), max_size=25),
)
def test_corrupted_command_streams_never_raise_at_the_mcu(
    ops: list[tuple[bool, int, int]],
) -> None:
    mcu = McuEmulator()
    link = McuLink()
    for tick in range(len(ops) + 1):
        mcu.send_sensor_frame(make_frame(tick))
    stream = bytearray()
    intact = []
    for tick, (corrupt, index, mask) in enumerate(ops):
        link.send_command(PistonCommand(tick, (10.0, 20.0, 30.0, 40.0), CommandFlags.ARMED))
        body = bytearray(link.data_to_send())
        if corrupt:
            body[index % len(body)] ^= mask
        else:
            intact.append(tick)
        stream += body
    mcu.receive_data(bytes(stream) + IDLE_LINE, 0.1)
    assert mcu.stats.frames_received >= len(intact)
    last = mcu.last_command()
    if intact:
        assert last is not None and last.tick >= intact[-1]
