"""GCS transports over real sockets on 127.0.0.1: channels per peer, bounded inbound work."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Awaitable, Callable

from autopilot.runtime.config import parse_gcs_url
from autopilot.runtime.gcs_transport import (
    MAX_UDP_PEERS,
    GcsChannel,
    GcsInbox,
    TcpIn,
    UdpIn,
    UdpOut,
    open_transport,
)


class _Sink:
    def __init__(self) -> None:
        self.events: asyncio.Queue[tuple[str, GcsChannel, bytes]] = asyncio.Queue()
        self.chunks: list[int] = []

    def channel_opened(self, channel: GcsChannel) -> None:
        self.events.put_nowait(("open", channel, b""))

    def channel_closed(self, channel: GcsChannel) -> None:
        self.events.put_nowait(("close", channel, b""))

    def data_received(self, channel: GcsChannel, data: bytes) -> None:
        self.chunks.append(len(data))
        self.events.put_nowait(("data", channel, data))

    async def next(self, kind: str) -> tuple[GcsChannel, bytes]:
        got, channel, data = await asyncio.wait_for(self.events.get(), 5.0)
        assert got == kind, (got, kind)
        return channel, data


def _run(scenario: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(asyncio.wait_for(scenario(), 20.0))


def _udp_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    return sock


async def _recvfrom(sock: socket.socket) -> tuple[bytes, tuple[str, int]]:
    loop = asyncio.get_running_loop()
    data, address = await asyncio.wait_for(loop.sock_recvfrom(sock, 65536), 5.0)
    return data, address


def test_udpout_sends_to_the_target_and_hears_its_replies() -> None:
    async def scenario() -> None:
        gcs = _udp_socket()
        port = gcs.getsockname()[1]
        sink = _Sink()
        inbox = GcsInbox(asyncio.get_running_loop(), sink)
        transport = await open_transport(parse_gcs_url(f"udpout:127.0.0.1:{port}"), sink, inbox)
        assert isinstance(transport, UdpOut)
        channel, _ = await sink.next("open")
        assert channel.peer == ("127.0.0.1", port)
        transport.send(channel, b"heartbeat")
        data, vehicle_address = await _recvfrom(gcs)
        assert data == b"heartbeat"
        gcs.sendto(b"command", vehicle_address)
        assert await sink.next("data") == (channel, b"command")
        assert inbox.counters[channel].sent == 9
        transport.close()
        assert (await sink.next("close"))[0] == channel
        gcs.close()

    _run(scenario)


def test_udpin_gives_each_peer_its_own_channel_and_replies_to_it() -> None:
    async def scenario() -> None:
        sink = _Sink()
        inbox = GcsInbox(asyncio.get_running_loop(), sink)
        transport = await open_transport(parse_gcs_url("udpin:127.0.0.1:0"), sink, inbox)
        assert isinstance(transport, UdpIn)
        address = transport.local_address
        first, second = _udp_socket(), _udp_socket()
        first.sendto(b"one", address)
        channel_1, _ = await sink.next("open")
        assert await sink.next("data") == (channel_1, b"one")
        second.sendto(b"two", address)
        channel_2, _ = await sink.next("open")
        assert await sink.next("data") == (channel_2, b"two")
        first.sendto(b"one again", address)
        assert await sink.next("data") == (channel_1, b"one again")
        assert channel_1.peer == first.getsockname() and channel_2.peer == second.getsockname()
        transport.send(channel_2, b"for two")
        assert await _recvfrom(second) == (b"for two", address)
        transport.send(channel_1, b"for one")
        assert await _recvfrom(first) == (b"for one", address)
        transport.close()
        closed = {(await sink.next("close"))[0], (await sink.next("close"))[0]}
        assert closed == {channel_1, channel_2}
        first.close()
        second.close()

    _run(scenario)


def test_udpin_peer_table_is_bounded() -> None:
    async def scenario() -> None:
        sink = _Sink()
        inbox = GcsInbox(asyncio.get_running_loop(), sink)
        transport = await open_transport(parse_gcs_url("udpin:127.0.0.1:0"), sink, inbox)
        assert isinstance(transport, UdpIn)
        peers = [_udp_socket() for _ in range(MAX_UDP_PEERS + 1)]
        channels = []
        for peer in peers[:MAX_UDP_PEERS]:
            peer.sendto(b"hb", transport.local_address)
            channels.append((await sink.next("open"))[0])
            await sink.next("data")
        peers[0].sendto(b"hb", transport.local_address)  # the first is now the freshest
        await sink.next("data")
        peers[-1].sendto(b"hb", transport.local_address)
        assert (await sink.next("close"))[0] == channels[1]  # least recently heard
        assert (await sink.next("open"))[0].peer == peers[-1].getsockname()
        transport.close()
        for peer in peers:
            peer.close()

    _run(scenario)


def test_tcpin_gives_each_connection_its_own_channel() -> None:
    async def scenario() -> None:
        sink = _Sink()
        inbox = GcsInbox(asyncio.get_running_loop(), sink)
        transport = await open_transport(parse_gcs_url("tcpin:127.0.0.1:0"), sink, inbox)
        assert isinstance(transport, TcpIn)
        host, port = transport.local_address
        reader_1, writer_1 = await asyncio.open_connection(host, port)
        channel_1, _ = await sink.next("open")
        reader_2, writer_2 = await asyncio.open_connection(host, port)
        channel_2, _ = await sink.next("open")
        writer_2.write(b"from two")
        assert await sink.next("data") == (channel_2, b"from two")
        transport.send(channel_1, b"to one")
        assert await asyncio.wait_for(reader_1.readexactly(6), 5.0) == b"to one"
        writer_1.close()
        assert (await sink.next("close"))[0] == channel_1
        transport.send(channel_1, b"gone")  # dropped, counted
        transport.close()
        assert (await sink.next("close"))[0] == channel_2
        assert await asyncio.wait_for(reader_2.read(), 5.0) == b""
        writer_2.close()

    _run(scenario)


def test_inbox_drains_in_budgeted_slices_letting_other_callbacks_run() -> None:
    async def scenario() -> None:
        loop = asyncio.get_running_loop()
        sink = _Sink()
        inbox = GcsInbox(loop, sink, budget_bytes=1000, limit_bytes=100_000)
        channel = GcsChannel(1, "udpin:127.0.0.1:1", ("127.0.0.1", 2))
        other = GcsChannel(2, "udpin:127.0.0.1:1", ("127.0.0.1", 3))
        inbox.put(channel, bytes(4500))
        inbox.put(other, b"x" * 10)
        seen_before_tick: list[int] = []
        loop.call_soon(lambda: seen_before_tick.append(sum(sink.chunks)))  # "a serial frame"
        total = 0
        while total < 4510:
            total += len((await asyncio.wait_for(sink.events.get(), 5.0))[2])
        assert seen_before_tick == [1000]  # only one slice ran ahead of it
        assert max(sink.chunks) <= 1000
        assert sum(sink.chunks) == 4510

    _run(scenario)


class _Flow:
    def __init__(self) -> None:
        self.calls: list[str] = []

    def pause(self, channel: GcsChannel) -> bool:
        self.calls.append("pause")
        return True

    def resume(self, channel: GcsChannel) -> None:
        self.calls.append("resume")


def test_inbox_drops_a_flood_of_datagrams_and_pauses_a_stream() -> None:
    async def scenario() -> None:
        loop = asyncio.get_running_loop()
        sink = _Sink()
        inbox = GcsInbox(loop, sink, budget_bytes=1000, limit_bytes=3000)
        udp = GcsChannel(1, "udpin:127.0.0.1:1", ("127.0.0.1", 2))
        for _ in range(5):
            inbox.put(udp, bytes(1000))
        assert inbox.counters[udp].dropped_in == 2000
        assert inbox.counters[udp].received == 3000
        tcp = GcsChannel(2, "tcpin:127.0.0.1:1", ("127.0.0.1", 3))
        flow = _Flow()
        inbox.put(tcp, bytes(5000), flow=flow)
        assert flow.calls == ["pause"]
        total = 0
        while total < 8000:
            total += len((await asyncio.wait_for(sink.events.get(), 5.0))[2])
        assert flow.calls == ["pause", "resume"]
        assert inbox.counters[tcp].dropped_in == 0

    _run(scenario)
