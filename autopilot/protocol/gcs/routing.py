"""Who a message came from and where replies go.

A *channel* is one transport partner as the runtime sees it (a udpout target, one udpin peer
address, one TCP connection). A *partner* is one MAVLink component behind a channel, named by
its system and component id: replies go back to the channel and ids that asked (reference
section 10, P0 item 3), and every per-partner transaction (parameter lists, mission uploads)
is keyed by a `Partner`, so two ground stations never share one.

Services do not pack bytes: they put messages in an `Outbox`, addressed to one channel or to
all of them, and the endpoint packs each with that channel's codec.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True, slots=True)
class Partner:
    """One MAVLink component on one channel.

    Attributes:
        channel: the runtime's handle for the transport partner.
        system_id: the sender's MAVLink system id.
        component_id: the sender's MAVLink component id.
    """

    channel: Hashable
    system_id: int
    component_id: int


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A message to send: to one channel, or to every channel when `channel` is None."""

    message: Any
    channel: Hashable | None


@dataclass(slots=True)
class Outbox:
    """Messages the services produced since the endpoint last drained it."""

    items: list[Outgoing] = field(default_factory=list)

    def reply(self, partner: Partner, message: Any) -> None:
        """Send `message` on the channel `partner` is on."""
        self.items.append(Outgoing(message, partner.channel))

    def to_channel(self, channel: Hashable, message: Any) -> None:
        """Send `message` on `channel`."""
        self.items.append(Outgoing(message, channel))

    def broadcast(self, message: Any) -> None:
        """Send `message` on every channel."""
        self.items.append(Outgoing(message, None))

    def drain(self) -> list[Outgoing]:
        """Return and forget everything queued."""
        items, self.items = self.items, []
        return items
