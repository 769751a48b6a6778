"""Ground-station transports: udpout, udpin and tcpin as channels of bytes, never blocking.

A *channel* (`GcsChannel`) is one transport partner: the udpout target, one remote address of a
udpin socket, or one accepted TCP connection. Transports report channels opening and closing and
bytes arriving to a `ChannelSink` (the daemon, which hands them to the sans-IO `GcsEndpoint`), and
take bytes to send per channel.

Two rules keep a slow or flooding ground station from delaying the control tick:

- Inbound bytes are not parsed in the socket callback. They go to a `GcsInbox` that is drained at
  most `DRAIN_BUDGET_BYTES` per loop iteration (then it yields with `call_soon`), so a serial
  frame that becomes readable waits for one budget's worth of MAVLink parsing at most. Each
  channel may hold `INBOX_LIMIT_BYTES` undrained: beyond that a UDP datagram is dropped (and
  counted) and a TCP connection is paused until its backlog halves.
- Outbound bytes are handed to the OS without waiting. When a channel's transport already holds
  what it cannot get rid of (`SEND_LIMIT_BYTES` on a TCP connection; asyncio's 64 KiB high-water
  mark on a UDP socket), new messages for it are dropped and counted: telemetry for a stalled
  peer is stale anyway, and memory stays bounded.

udpin keeps at most `MAX_UDP_PEERS` remote addresses; a new one beyond that evicts the one heard
from least recently (as its channel closing), so a port scan cannot grow the peer table.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Protocol

from autopilot.runtime.config import GcsTransport, GcsUrl

logger = logging.getLogger(__name__)

DRAIN_BUDGET_BYTES = 2048
INBOX_LIMIT_BYTES = 64 * 1024
SEND_LIMIT_BYTES = 64 * 1024
MAX_UDP_PEERS = 8

_channel_numbers = itertools.count(1)


@dataclass(frozen=True, slots=True)
class GcsChannel:
    """One transport partner (hashable: the endpoint keys its state by it).

    Attributes:
        number: unique within the process, in the order channels opened.
        url: the `--gcs` URL it belongs to.
        peer: remote (host, port), or None for udpout before anything is known.
    """

    number: int
    url: str
    peer: tuple[str, int] | None

    def __str__(self) -> str:
        peer = "" if self.peer is None else f" from {self.peer[0]}:{self.peer[1]}"
        return f"#{self.number} {self.url}{peer}"


def new_channel(url: GcsUrl, peer: tuple[str, int] | None) -> GcsChannel:
    """A channel with the next process-wide number."""
    return GcsChannel(next(_channel_numbers), str(url), peer)


class ChannelSink(Protocol):
    """What a transport reports to (the daemon)."""

    def channel_opened(self, channel: GcsChannel) -> None: ...

    def channel_closed(self, channel: GcsChannel) -> None: ...

    def data_received(self, channel: GcsChannel, data: bytes) -> None: ...


@dataclass(slots=True)
class ChannelCounters:
    """Per-channel byte counters."""

    received: int = 0
    sent: int = 0
    dropped_in: int = 0
    dropped_out: int = 0


class _Flow(Protocol):
    """The part of a transport the inbox uses to pause a stream while its backlog drains."""

    def pause(self, channel: GcsChannel) -> bool: ...

    def resume(self, channel: GcsChannel) -> None: ...


class GcsInbox:
    """Received bytes per channel, drained to the sink in bounded slices.

    Args:
        loop: the running loop (for `call_soon`).
        sink: where drained bytes go.
        budget_bytes: most bytes handed to the sink per loop iteration.
        limit_bytes: most bytes one channel may hold undrained.
    """

    def __init__(self, loop: asyncio.AbstractEventLoop, sink: ChannelSink,
                 budget_bytes: int = DRAIN_BUDGET_BYTES,
                 limit_bytes: int = INBOX_LIMIT_BYTES) -> None:
        self._loop = loop
        self._sink = sink
        self._budget = budget_bytes
        self._limit = limit_bytes
        self._pending: OrderedDict[GcsChannel, bytearray] = OrderedDict()
        self._paused: dict[GcsChannel, _Flow] = {}
        self._scheduled = False
        self.counters: dict[GcsChannel, ChannelCounters] = {}

    def put(self, channel: GcsChannel, data: bytes, flow: _Flow | None = None) -> None:
        """Queue bytes from `channel`.

        A datagram that would take the channel past the limit is dropped; a stream (`flow`
        given) is paused instead, and resumed when its backlog is below half the limit.
        """
        counters = self.counters.setdefault(channel, ChannelCounters())
        backlog = self._pending.setdefault(channel, bytearray())
        if flow is None and len(backlog) + len(data) > self._limit:
            counters.dropped_in += len(data)
            return
        backlog += data
        counters.received += len(data)
        if flow is not None and len(backlog) > self._limit and flow.pause(channel):
            self._paused[channel] = flow
        if not self._scheduled:
            self._scheduled = True
            self._loop.call_soon(self._drain)

    def backlog(self, channel: GcsChannel) -> int:
        """Bytes from `channel` not yet handed to the sink."""
        return len(self._pending.get(channel, b""))

    def forget(self, channel: GcsChannel) -> None:
        """Drop what a closed channel left undrained."""
        self._pending.pop(channel, None)
        self._paused.pop(channel, None)
        self.counters.pop(channel, None)

    def _drain(self) -> None:
        self._scheduled = False
        budget = self._budget
        while budget > 0 and self._pending:
            channel, backlog = next(iter(self._pending.items()))
            chunk = bytes(backlog[:budget])
            del backlog[:budget]
            budget -= len(chunk)
            self._pending.move_to_end(channel)
            if not backlog:
                del self._pending[channel]
            flow = self._paused.get(channel)
            if flow is not None and len(backlog) < self._limit // 2:
                del self._paused[channel]
                flow.resume(channel)
            if chunk:
                self._sink.data_received(channel, chunk)
        if self._pending and not self._scheduled:
            self._scheduled = True
            self._loop.call_soon(self._drain)


def _peer(address: Any) -> tuple[str, int]:
    return (str(address[0]), int(address[1]))


class _DatagramProtocol(asyncio.DatagramProtocol):
    """Hands datagrams to its owner; `backed_up` follows asyncio's write flow control (the
    transport pauses its protocol above 64 KiB of unsent datagrams)."""

    def __init__(self, owner: _UdpBase) -> None:
        self._owner = owner
        self.backed_up = False

    def pause_writing(self) -> None:
        self.backed_up = True

    def resume_writing(self) -> None:
        self.backed_up = False

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self._owner.datagram(data, _peer(addr))

    def error_received(self, exc: Exception) -> None:
        logger.debug("%s: %s", self._owner.url, exc)


class _UdpBase:
    def __init__(self, url: GcsUrl, sink: ChannelSink, inbox: GcsInbox) -> None:
        self.url = url
        self._sink = sink
        self._inbox = inbox
        self._loop = asyncio.get_running_loop()
        self._transport: asyncio.DatagramTransport | None = None
        self._protocol = _DatagramProtocol(self)
        self._peers: OrderedDict[GcsChannel, tuple[str, int]] = OrderedDict()

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        raise NotImplementedError

    def send(self, channel: GcsChannel, data: bytes) -> None:
        """Send one datagram to the channel's peer, unless the socket is backed up."""
        counters = self._inbox.counters.setdefault(channel, ChannelCounters())
        transport = self._transport
        peer = self._peers.get(channel)
        if transport is None or peer is None or self._protocol.backed_up:
            counters.dropped_out += len(data)
            return
        transport.sendto(data, peer)
        counters.sent += len(data)

    @property
    def local_address(self) -> tuple[str, int]:
        """The socket's own (host, port): where a udpin URL with port 0 ended up."""
        assert self._transport is not None
        return _peer(self._transport.get_extra_info("sockname"))

    def close(self) -> None:
        """Close the socket and report every channel closed."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        for channel in list(self._peers):
            self._closed(channel)

    def _closed(self, channel: GcsChannel) -> None:
        del self._peers[channel]
        self._inbox.forget(channel)
        self._sink.channel_closed(channel)


class UdpOut(_UdpBase):
    """`udpout:HOST:PORT`: one channel, sending to HOST:PORT and hearing its replies."""

    async def open(self) -> None:
        """Create the socket (connected to the target) and open the channel."""
        transport, _ = await self._loop.create_datagram_endpoint(
            lambda: self._protocol, remote_addr=(self.url.host, self.url.port))
        self._transport = transport
        channel = new_channel(self.url, (self.url.host, self.url.port))
        self._peers[channel] = (self.url.host, self.url.port)
        self._sink.channel_opened(channel)

    def send(self, channel: GcsChannel, data: bytes) -> None:
        """Send one datagram to the target (a connected socket: no address)."""
        counters = self._inbox.counters.setdefault(channel, ChannelCounters())
        transport = self._transport
        if transport is None or self._protocol.backed_up:
            counters.dropped_out += len(data)
            return
        transport.sendto(data)
        counters.sent += len(data)

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        channel = next(iter(self._peers), None)
        if channel is not None:
            self._inbox.put(channel, data)


class UdpIn(_UdpBase):
    """`udpin:HOST:PORT`: listen; every remote address that sends is its own channel."""

    async def open(self) -> None:
        """Bind the socket."""
        transport, _ = await self._loop.create_datagram_endpoint(
            lambda: self._protocol, local_addr=(self.url.host, self.url.port))
        self._transport = transport

    def datagram(self, data: bytes, peer: tuple[str, int]) -> None:
        channel = next((ch for ch, address in self._peers.items() if address == peer), None)
        if channel is None:
            if len(self._peers) >= MAX_UDP_PEERS:
                oldest = next(iter(self._peers))
                logger.info("%s: peer table full, forgetting %s", self.url, oldest)
                self._closed(oldest)
            channel = new_channel(self.url, peer)
            self._peers[channel] = peer
            logger.info("ground station %s", channel)
            self._sink.channel_opened(channel)
        else:
            self._peers.move_to_end(channel)
        self._inbox.put(channel, data)


class _StreamProtocol(asyncio.Protocol):
    def __init__(self, owner: TcpIn) -> None:
        self._owner = owner
        self._channel: GcsChannel | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self._channel = self._owner.connected(transport)

    def data_received(self, data: bytes) -> None:
        assert self._channel is not None
        self._owner.received(self._channel, data)

    def connection_lost(self, exc: Exception | None) -> None:
        if self._channel is not None:
            self._owner.disconnected(self._channel)


class TcpIn:
    """`tcpin:HOST:PORT`: listen; every accepted connection is its own channel."""

    def __init__(self, url: GcsUrl, sink: ChannelSink, inbox: GcsInbox) -> None:
        self.url = url
        self._sink = sink
        self._inbox = inbox
        self._loop = asyncio.get_running_loop()
        self._server: asyncio.Server | None = None
        self._connections: dict[GcsChannel, asyncio.Transport] = {}

    async def open(self) -> None:
        """Start listening."""
        self._server = await self._loop.create_server(
            lambda: _StreamProtocol(self), self.url.host, self.url.port)

    @property
    def listening(self) -> bool:
        """`open` has finished: the socket accepts connections."""
        return self._server is not None

    @property
    def local_address(self) -> tuple[str, int]:
        """The listening socket's (host, port)."""
        assert self._server is not None
        return _peer(self._server.sockets[0].getsockname())

    def connected(self, transport: asyncio.Transport) -> GcsChannel:
        channel = new_channel(self.url, _peer(transport.get_extra_info("peername")))
        self._connections[channel] = transport
        logger.info("ground station %s", channel)
        self._sink.channel_opened(channel)
        return channel

    def received(self, channel: GcsChannel, data: bytes) -> None:
        self._inbox.put(channel, data, flow=self)

    def disconnected(self, channel: GcsChannel) -> None:
        if self._connections.pop(channel, None) is not None:
            logger.info("ground station %s disconnected", channel)
            self._inbox.forget(channel)
            self._sink.channel_closed(channel)

    def pause(self, channel: GcsChannel) -> bool:
        """Stop reading a connection whose backlog is full; False if it is gone."""
        transport = self._connections.get(channel)
        if transport is None:
            return False
        transport.pause_reading()
        return True

    def resume(self, channel: GcsChannel) -> None:
        """Read a paused connection again."""
        transport = self._connections.get(channel)
        if transport is not None and not transport.is_closing():
            transport.resume_reading()

    def send(self, channel: GcsChannel, data: bytes) -> None:
        """Queue bytes on the connection unless it already holds SEND_LIMIT_BYTES."""
        counters = self._inbox.counters.setdefault(channel, ChannelCounters())
        transport = self._connections.get(channel)
        if transport is None or transport.get_write_buffer_size() > SEND_LIMIT_BYTES:
            counters.dropped_out += len(data)
            return
        transport.write(data)
        counters.sent += len(data)

    def close(self) -> None:
        """Stop listening and close every connection (each reported closed)."""
        if self._server is not None:
            self._server.close()
            self._server = None
        for channel, transport in list(self._connections.items()):
            transport.abort()
            self.disconnected(channel)


Transport = UdpOut | UdpIn | TcpIn
"""One `--gcs` URL's transport: `send(channel, data)` without blocking, `close()`."""


def make_transport(url: GcsUrl, sink: ChannelSink, inbox: GcsInbox) -> Transport:
    """The transport of one `--gcs` URL, not yet open (call `open()`, or use `open_transport`)."""
    if url.transport is GcsTransport.UDPOUT:
        return UdpOut(url, sink, inbox)
    if url.transport is GcsTransport.UDPIN:
        return UdpIn(url, sink, inbox)
    return TcpIn(url, sink, inbox)


async def open_transport(url: GcsUrl, sink: ChannelSink, inbox: GcsInbox) -> Transport:
    """Make the transport of one `--gcs` URL and open its sockets.

    Raises:
        OSError: the address cannot be bound or resolved (the message names the URL).
    """
    transport = make_transport(url, sink, inbox)
    await open_or_explain(transport)
    return transport


async def open_or_explain(transport: Transport) -> None:
    """`transport.open()`, with the URL in the message of an OSError."""
    try:
        await transport.open()
    except OSError as err:
        raise OSError(err.errno, f"{transport.url}: {err.strerror or err}") from err
    logger.info("ground stations on %s", transport.url)
