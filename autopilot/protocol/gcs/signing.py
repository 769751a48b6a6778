"""MAVLink 2 message signing on every ground-station channel (the MAVLink signing guide).

The checking and making of signatures is pymavlink's (`MavlinkCodec.sign`); this module decides
what the key is, what the signing clock says, and what is said about it:

- Key. None (signing off: everything is accepted, nothing signed) or 32 bytes, set at boot
  (the runtime's key file) or by SETUP_SIGNING. SETUP_SIGNING is refused while armed; an
  all-zero key removes signing and is accepted only when the SETUP_SIGNING itself arrived
  signed with the current key; the answer is signed with the old key, and an answer to a new
  key with the new one, so that a ground station that switched already accepts it. With a key
  set pymavlink refuses every unsigned or badly signed frame before it is decoded, except
  RADIO_STATUS and RADIO (what ArduPilot and MAVProxy let through unsigned: a radio modem
  cannot sign). SETUP_SIGNING is always answered with a
  STATUSTEXT to its sender (QGroundControl waits for an answer); the refused frames never are.
- Streams. One table of (link id, system id, component id) -> last timestamp, pymavlink's own,
  shared by the codecs of every channel: a captured frame replayed from another address (a new
  udpin channel) is as old as on the channel it was captured on. Each channel signs with its own
  link id.
- Clock. The timestamp (10 us units since 2015-01-01 UTC) moves with `now` from the boot
  value, and up to any newer timestamp pymavlink accepts. It is handed to the runtime for saving
  (`SigningTimestampDue`) at boot and whenever it has moved `SAVE_EVERY_S` past the saved one,
  so the saved value is never more than that behind. At boot it resumes `BOOT_ADVANCE_S` ahead
  of the saved value (`boot_timestamp`): pymavlink accepts a stream it has not seen yet if its
  timestamp is at most `NEW_STREAM_WINDOW_S` behind ours, so anything signed before the restart
  (at most SAVE_EVERY_S past the saved value) is then too old.
- Refusals are counted per channel (`ChannelStats.signature_refused`) and reported once per
  partner: a STATUSTEXT to the channels that have sent signed traffic (never to the refused
  sender's, unless it signs too) and an event for the log. Reports go out at most once per
  `REPORT_INTERVAL_S`; partners new in between are summed into the next ("... +41 others"),
  so a flood of made-up ids cannot turn into a flood on the radio. The table of partners holds
  at most `MAX_REFUSED_PARTNERS` and forgets one silent for `REFUSAL_MEMORY_S`.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.state import Severity, StatusText
from autopilot.errors import LocalLinkError
from autopilot.protocol.gcs.routing import Partner
from autopilot.protocol.mavlink_codec import MavlinkCodec

KEY_LENGTH = 32
EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01T00:00:00Z, the signing timestamp's zero."""
TICKS_PER_S = 100_000
"""The signing timestamp counts 10 us units."""
SAVE_EVERY_S = 30.0
NEW_STREAM_WINDOW_S = 60.0
"""pymavlink accepts a stream it has not seen if its timestamp is at most this far behind."""
BOOT_ADVANCE_S = SAVE_EVERY_S + NEW_STREAM_WINDOW_S + 10.0
ALLOWED_UNSIGNED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO})
MAX_REFUSED_PARTNERS = 256
REPORT_INTERVAL_S = 10.0
REFUSAL_MEMORY_S = 600.0
_ZERO_KEY = bytes(KEY_LENGTH)


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key MAVProxy's `signing setup PASSPHRASE` (and QGroundControl) derive:
    SHA-256 of the passphrase."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def boot_timestamp(saved: int, unix_s: float) -> int:
    """The signing timestamp a boot starts from: `BOOT_ADVANCE_S` past the saved one, or the
    wall clock's if that is later (a vehicle whose clock is set)."""
    wall = int((unix_s - EPOCH_UNIX_S) * TICKS_PER_S)
    return max(saved + int(BOOT_ADVANCE_S * TICKS_PER_S), wall)


@dataclass(frozen=True, slots=True)
class SigningKeyChanged:
    """SETUP_SIGNING changed the key; the runtime stores it (None: signing removed)."""

    key: bytes | None


@dataclass(frozen=True, slots=True)
class SigningTimestampDue:
    """The runtime should store the signing timestamp now (see the module docstring)."""

    timestamp: int


@dataclass(frozen=True, slots=True)
class SignatureRefused:
    """Frames refused for their signature from a partner not reported before (for the log).

    Attributes:
        partner: the newest such partner.
        others: further new partners since the previous report.
    """

    partner: Partner
    others: int = 0

    def text(self) -> str:
        """The operator's one line (a STATUSTEXT fits 50 characters)."""
        who = f"{self.partner.system_id}/{self.partner.component_id}"
        more = f" +{self.others} others" if self.others else ""
        return f"signing: packets from {who}{more} refused"


SigningEvent = SigningKeyChanged | SigningTimestampDue | SignatureRefused


@dataclass(slots=True)
class _Refusals:
    count: int
    last_s: float


class SigningService:
    """The key, the clock and the refusal reports of every channel. Pure: calls take `now`.

    Args:
        key: the key at boot, or None.
        timestamp: the signing timestamp at boot (`boot_timestamp`).
        now: monotonic time at boot, s.
    """

    def __init__(self, key: bytes | None, timestamp: int, now: float) -> None:
        self._key = _checked(key)
        self._base = (timestamp, now)
        self._timestamp = timestamp
        self._saved: int | None = None
        self._streams: dict[tuple[int, int, int], int] = {}
        self._codecs: dict[Hashable, tuple[MavlinkCodec, int]] = {}
        self._next_link_id = 0
        self._trusted: set[Hashable] = set()
        self._refused: dict[Partner, _Refusals] = {}
        self._events: list[SigningEvent] = []
        self._removing = False
        self._next_report_s = -math.inf
        self._unreported: list[Partner] = []
        self._reports: list[SignatureRefused] = []

    @property
    def enabled(self) -> bool:
        """A key is set."""
        return self._key is not None

    def trusted_channels(self) -> list[Hashable]:
        """Channels that have sent a correctly signed frame since the key was set."""
        return [channel for channel in self._codecs if channel in self._trusted]

    @property
    def streams(self) -> int:
        """Signed streams seen (entries of the shared timestamp table)."""
        return len(self._streams)

    # Channels and frames.

    def attach(self, channel: Hashable, codec: MavlinkCodec) -> None:
        """A new channel: its codec signs with the current key and its own link id."""
        self._codecs[channel] = (codec, self._next_link_id)
        self._next_link_id = (self._next_link_id + 1) % 256
        codec.signing_timestamp = self._timestamp
        self._apply(channel)

    def detach(self, channel: Hashable) -> None:
        """A channel went away."""
        self._codecs.pop(channel, None)
        self._trusted.discard(channel)

    def before_pack(self, codec: MavlinkCodec, now: float) -> None:
        """Bring the codec's timestamp up to the signing clock before it signs a frame."""
        codec.signing_timestamp = max(codec.signing_timestamp, self.timestamp(now))

    def after_io(self, codec: MavlinkCodec) -> None:
        """Take in what the codec's timestamp moved to (a frame signed, a newer one accepted)."""
        self._timestamp = max(self._timestamp, codec.signing_timestamp)

    def accepted(self, channel: Hashable, message: Any) -> None:
        """A decoded frame: a signed one makes its channel trusted."""
        if self._key is not None and getattr(message, "_signed", False):
            self._trusted.add(channel)

    def refused(self, partner: Partner, now: float) -> None:
        """Count a frame refused for its signature; report a new partner (see the module)."""
        refusals = self._refused.get(partner)
        if refusals is not None:
            refusals.count += 1
            refusals.last_s = now
            return
        if len(self._refused) >= MAX_REFUSED_PARTNERS:
            del self._refused[min(self._refused, key=lambda p: self._refused[p].last_s)]
        self._refused[partner] = _Refusals(1, now)
        self._unreported.append(partner)
        self._report(now)

    def drain_reports(self) -> list[SignatureRefused]:
        """Refusal reports due since the last call (each also queued as an event)."""
        reports, self._reports = self._reports, []
        return reports

    def refused_partners(self) -> dict[Partner, int]:
        """Partners with refused frames still remembered, and how many each."""
        return {partner: r.count for partner, r in self._refused.items()}

    # SETUP_SIGNING.

    def setup(self, message: Any, armed: bool, now: float) -> StatusText:
        """Apply SETUP_SIGNING; returns the answer for its sender."""
        key = bytes(message.secret_key)
        if armed:
            return StatusText(Severity.WARNING, "signing: key not changed while armed")
        if len(key) != KEY_LENGTH:
            return StatusText(Severity.WARNING, "signing: the key must be 32 bytes")
        if key == _ZERO_KEY:
            if self._key is None:
                return StatusText(Severity.INFO, "signing: already off")
            if not getattr(message, "_signed", False):
                return StatusText(Severity.WARNING, "signing: remove only over a signed link")
            self._removing = True
            return StatusText(Severity.NOTICE, "signing: off, unsigned packets accepted")
        self._timestamp = max(self._timestamp, int(message.initial_timestamp))
        self._set_key(key)
        return StatusText(Severity.NOTICE, "signing: key set, unsigned packets refused")

    def apply_pending(self) -> None:
        """Remove the key once the answer to the SETUP_SIGNING that removed it has been signed
        (with the old key: the sender may still hold it)."""
        if self._removing:
            self._removing = False
            self._set_key(None)

    # Time.

    def timestamp(self, now: float) -> int:
        """The signing clock at `now`."""
        base_timestamp, base_now = self._base
        self._timestamp = max(self._timestamp,
                              base_timestamp + int((now - base_now) * TICKS_PER_S))
        return self._timestamp

    def poll(self, now: float) -> None:
        """Ask for the timestamp to be saved when due; forget partners silent for long."""
        timestamp = self.timestamp(now)
        if self._key is not None and (
                self._saved is None or timestamp >= self._saved + SAVE_EVERY_S * TICKS_PER_S):
            self._saved = timestamp
            self._events.append(SigningTimestampDue(timestamp))
        self._report(now)
        stale = [p for p, r in self._refused.items() if now - r.last_s >= REFUSAL_MEMORY_S]
        for partner in stale:
            del self._refused[partner]

    def next_deadline(self) -> float | None:
        """When the timestamp is next due for saving, s (None without a key)."""
        if self._key is None or self._saved is None:
            return None if self._key is None else self._base[1]
        base_timestamp, base_now = self._base
        return base_now + (self._saved + SAVE_EVERY_S * TICKS_PER_S - base_timestamp) / TICKS_PER_S

    def drain_events(self) -> list[SigningEvent]:
        """Events since the last call."""
        events, self._events = self._events, []
        return events

    # Internals.

    def _report(self, now: float) -> None:
        if self._unreported and now >= self._next_report_s:
            report = SignatureRefused(self._unreported[-1], len(self._unreported) - 1)
            self._unreported = []
            self._next_report_s = now + REPORT_INTERVAL_S
            self._reports.append(report)
            self._events.append(report)

    def _set_key(self, key: bytes | None) -> None:
        self._key = key
        self._streams.clear()
        self._trusted.clear()
        self._saved = None
        for channel in self._codecs:
            self._apply(channel)
        self._events.append(SigningKeyChanged(key))

    def _apply(self, channel: Hashable) -> None:
        codec, link_id = self._codecs[channel]
        if self._key is None:
            codec.unsign()
        else:
            codec.sign(self._key, link_id, self._streams, ALLOWED_UNSIGNED.__contains__)


def _checked(key: bytes | None) -> bytes | None:
    if key is not None and len(key) != KEY_LENGTH:
        raise LocalLinkError(f"a signing key has {KEY_LENGTH} bytes, not {len(key)}")
    return None if key == _ZERO_KEY else key
