"""The parameter protocol (reference section 3): list, read and set over PARAM_* messages.

Encoding: every parameter goes out as MAV_PARAM_TYPE_REAL32 carrying its value, so byte-wise
readers (QGroundControl's generic plugin, MAVSDK) and C-cast readers (MAVProxy for a
non-PX4 autopilot) see the same number (reference 3.3); integer parameters are whole floats.
`param_count` is this component's count and `param_index` the registry's stable index.

- PARAM_REQUEST_LIST (target component ours or 0): a paced list to that partner, one
  PARAM_VALUE every `LIST_INTERVAL_S`; a new request from the same partner restarts it, and
  lists to different partners run side by side, at most `MAX_LISTS` of them.
- PARAM_REQUEST_READ: by name when param_index is -1, otherwise by index; the answer goes to
  the requester. An unknown name or index is answered with PARAM_ERROR DOES_NOT_EXIST.
- PARAM_SET: the stored value is echoed as PARAM_VALUE on every channel (so a second ground
  station stays in step); a refusal echoes the old value, sends PARAM_ERROR to the requester
  (VALUE_OUT_OF_RANGE, also for a type other than REAL32) and the reason as a
  STATUSTEXT. An unknown name gets PARAM_ERROR DOES_NOT_EXIST and a STATUSTEXT.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.api import ParamAccess
from autopilot.core.state import Severity, StatusText
from autopilot.errors import ParamError
from autopilot.protocol.gcs.routing import Outbox, Partner, remember

LIST_INTERVAL_S = 0.025
"""Pacing of a PARAM_REQUEST_LIST answer: 40 PARAM_VALUE/s (reference: 10..50 per second)."""
MAX_LISTS = 8
"""Most lists running at once; a request beyond ends the oldest (it can ask again)."""

PARAM_TYPE_REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
NAME_LENGTH = 16
WRONG_TYPE_ERROR = mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
"""PARAM_ERROR code for a PARAM_SET whose type is not REAL32: pymavlink 2.4.50's MAV_PARAM_ERROR
has no type-mismatch entry, so the nearest one is used and the STATUSTEXT names the cause."""


def decode_name(raw: str | bytes) -> str:
    """param_id as text: up to 16 characters, NUL-terminated only when shorter."""
    text = raw.decode("ascii", errors="replace") if isinstance(raw, bytes) else raw
    return text.split("\0", 1)[0]


@dataclass(slots=True)
class _ListTransfer:
    next_index: int
    next_time: float


class ParamService:
    """Answers PARAM_* for one component. Pure: every call takes `now` (monotonic s)."""

    def __init__(self, params: ParamAccess, outbox: Outbox,
                 notify: Callable[[Partner, StatusText], None]) -> None:
        self._params = params
        self._outbox = outbox
        self._notify = notify
        self._lists: dict[Partner, _ListTransfer] = {}

    def request_list(self, partner: Partner, now: float) -> None:
        """PARAM_REQUEST_LIST: start (or restart) the paced list for `partner`."""
        remember(self._lists, partner, _ListTransfer(next_index=0, next_time=now), MAX_LISTS)
        self.poll(now)

    def request_read(self, partner: Partner, name: str, index: int) -> None:
        """PARAM_REQUEST_READ: by name when `index` is -1, else by index."""
        count = self._params.count()
        if index == -1:
            found = self._lookup(name)
            if found is None:
                self._error(partner, name, -1, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)
                self._notify(partner, StatusText(Severity.WARNING, f"no parameter {name}"))
                return
            index = found
        elif not 0 <= index < count:
            self._error(partner, "", index, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            return
        self._outbox.reply(partner, self._value_message(index))

    def set(self, partner: Partner, name: str, value: float, param_type: int) -> None:
        """PARAM_SET: store and echo the stored value; on refusal echo the old one."""
        index = self._lookup(name)
        if index is None:
            self._error(partner, name, -1, mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            self._notify(partner, StatusText(Severity.WARNING, f"no parameter {name}"))
            return
        stored_name = self._params.name_at(index)
        if param_type != PARAM_TYPE_REAL32:
            self._refuse(partner, stored_name, index, WRONG_TYPE_ERROR,
                         f"{stored_name}: send REAL32 (type 9)")
            return
        try:
            self._params.set(stored_name, value)
        except ParamError as exc:
            self._refuse(partner, stored_name, index, mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                         str(exc))
            return
        self._outbox.broadcast(self._value_message(index))

    def poll(self, now: float) -> None:
        """Send the list entries that are due."""
        count = self._params.count()
        for partner, transfer in list(self._lists.items()):
            while transfer.next_time <= now and transfer.next_index < count:
                self._outbox.reply(partner, self._value_message(transfer.next_index))
                transfer.next_index += 1
                transfer.next_time += LIST_INTERVAL_S
            if transfer.next_index >= count:
                del self._lists[partner]

    def next_deadline(self) -> float | None:
        """When the next list entry is due, s."""
        return min((t.next_time for t in self._lists.values()), default=None)

    def forget_channel(self, channel: object) -> None:
        """Stop lists to partners on a removed channel."""
        self._lists = {p: t for p, t in self._lists.items() if p.channel != channel}

    def _lookup(self, name: str) -> int | None:
        index = self._params.index_of(name)
        return self._params.index_of(name.upper()) if index is None else index

    def _refuse(self, partner: Partner, name: str, index: int, error: int, reason: str) -> None:
        # PARAM_ERROR before the old-value echo: MAVSDK resends a PARAM_SET as soon as an echo
        # differs from what it asked for, and a late PARAM_ERROR from that resend would then be
        # taken as the answer to the client's next set of the same parameter.
        self._error(partner, name, index, error)
        self._outbox.broadcast(self._value_message(index))
        self._notify(partner, StatusText(Severity.WARNING, reason))

    def _value_message(self, index: int) -> Any:
        name = self._params.name_at(index)
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), float(self._params.value(name)), PARAM_TYPE_REAL32,
            self._params.count(), index,
        )

    def _error(self, partner: Partner, name: str, index: int, error: int) -> None:
        self._outbox.reply(partner, mavlink.MAVLink_param_error_message(
            partner.system_id, partner.component_id, name[:NAME_LENGTH].encode("ascii", "replace"),
            index, error,
        ))
