"""The mission protocol for mission_type 0 (reference section 4.5), fence and rally answered empty.

Theory of operation. Uploads are a state machine with one transfer at a time, owned by the
partner (channel, system id, component id) that sent MISSION_COUNT:

- IDLE --COUNT(n)--> RECEIVING: MISSION_REQUEST_INT(0) to the owner, timer armed. COUNT(0)
  clears the mission; n above `MISSION_CAPACITY` is answered NO_SPACE and stays IDLE.
- RECEIVING --ITEM(seq == next)--> the item is checked (`autopilot.core.mission_items`); a
  refusal is ACKed with its MAV_MISSION_RESULT and the transfer ends with the old mission kept.
  A good item is buffered and the next one requested; after the last one the core is handed
  the whole mission at once (`replace_mission`), and the ACK ACCEPTED carries its opaque_id.
- An item with another seq is dropped and the expected one requested again (not an error:
  reference 4.1 and 9). The timer re-requests after `FIRST_REQUEST_TIMEOUT_S` for item 0 and
  `ITEM_TIMEOUT_S` for later ones; after `MAX_RETRIES` silent re-requests the transfer ends
  with OPERATION_CANCELLED.
- COUNT from the owner restarts; COUNT or CLEAR_ALL from anyone else is DENIED while a
  transfer runs, and their items are ignored. MISSION_ACK(OPERATION_CANCELLED) from the owner
  ends the transfer.
- After an accepted upload the final ACK is remembered for `FINAL_ACK_MEMORY_S`: if the last
  item arrives again (the GCS lost the ACK) the same ACK is sent again, and nothing else.

`TRANSITIONS` lists every (state, input) pair; a pair missing from it is a bug and raises.
Downloads, MISSION_SET_CURRENT and other mission types need no state and are answered the
same way in both states: MISSION_REQUEST_LIST gets MISSION_COUNT (0 when empty) with the
opaque_id, MISSION_REQUEST_INT and MISSION_REQUEST (old clients) get MISSION_ITEM_INT for any
seq in any order, an out-of-range seq gets INVALID_SEQUENCE. Fence and rally (types 1, 2) are
always empty: a list gets count 0, an upload UNSUPPORTED, a clear ACCEPTED.
"""

from __future__ import annotations

import enum
import math
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.core.api import VehicleApi
from autopilot.core.mission_items import (
    GLOBAL_FRAMES,
    LOCAL_SCALE,
    MISSION_CAPACITY,
    Frame,
    MissionLimits,
    MissionResult,
    check_item,
)
from autopilot.core.state import MissionItem, Severity, StatusText
from autopilot.errors import LocalLinkError
from autopilot.protocol.gcs.routing import Outbox, Partner
from autopilot.protocol.gcs.wire_extras import MissionAckExt, MissionCountExt

FIRST_REQUEST_TIMEOUT_S = 1.5
ITEM_TIMEOUT_S = 0.25
MAX_RETRIES = 5
FINAL_ACK_MEMORY_S = 2.0

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2
MISSION_TYPE_ALL = 255

_ITEM_LAYOUT = struct.Struct("<HBHBBffffiif")


def mission_opaque_id(items: tuple[MissionItem, ...]) -> int:
    """A 32-bit id of the mission's content (CRC32; never 0, which means "unsupported")."""
    crc = zlib.crc32(b"reefglider-mission")
    for item in items:
        crc = zlib.crc32(_ITEM_LAYOUT.pack(
            item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
            item.param2, item.param3, item.param4, item.x, item.y, item.z), crc)
    return crc or 1


class UploadState(enum.Enum):
    """Upload side of the mission protocol."""

    IDLE = enum.auto()
    RECEIVING = enum.auto()


class UploadInput(enum.Enum):
    """What can happen to the upload side; *_OTHER comes from a partner that is not the owner
    of the running transfer (only possible while RECEIVING)."""

    COUNT = enum.auto()
    ITEM = enum.auto()
    CLEAR_ALL = enum.auto()
    CANCEL = enum.auto()
    TIMEOUT = enum.auto()
    COUNT_OTHER = enum.auto()
    ITEM_OTHER = enum.auto()
    CLEAR_ALL_OTHER = enum.auto()
    CANCEL_OTHER = enum.auto()


@dataclass(slots=True)
class _Upload:
    owner: Partner
    count: int
    limits: MissionLimits
    items: list[MissionItem] = field(default_factory=list)
    retries: int = 0
    deadline: float = 0.0


@dataclass(frozen=True, slots=True)
class _FinalAck:
    owner: Partner
    last_seq: int
    opaque_id: int
    until: float


@dataclass(frozen=True, slots=True)
class _Event:
    """One upload-side input with what it carried."""

    partner: Partner
    now: float
    count: int = 0
    seq: int = -1
    mission_type: int = MISSION_TYPE_MISSION
    item: MissionItem | None = None
    refusal: tuple[MissionResult, str] | None = None


def item_from_message(message: Any) -> tuple[MissionItem | None, tuple[MissionResult, str] | None]:
    """MissionItem from MISSION_ITEM_INT, or from float MISSION_ITEM (lat/lon scaled by 1e7 in
    global frames, metres by 1e4 in MAV_FRAME_LOCAL_NED as MISSION_ITEM_INT carries them;
    elsewhere x and y must be whole numbers, as MissionItem stores integers)."""
    x, y = message.x, message.y
    if message.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_ITEM:
        if message.frame in GLOBAL_FRAMES:
            x, y = _scaled(x), _scaled(y)
        elif message.frame == Frame.LOCAL_NED:
            x, y = _scaled(x, LOCAL_SCALE), _scaled(y, LOCAL_SCALE)
        else:
            for value, result in ((x, MissionResult.INVALID_PARAM5_X),
                                  (y, MissionResult.INVALID_PARAM6_Y)):
                if not (math.isfinite(value) and value == math.floor(value)):
                    return None, (result, f"item {message.seq}: x and y must be whole numbers")
            x, y = int(x), int(y)
    if x is None or y is None:
        return None, (MissionResult.INVALID_PARAM5_X, f"item {message.seq}: bad latitude/longitude")
    return MissionItem(
        seq=message.seq, frame=message.frame, command=message.command, current=message.current,
        autocontinue=message.autocontinue, param1=message.param1, param2=message.param2,
        param3=message.param3, param4=message.param4, x=x, y=y, z=message.z,
    ), None


def _scaled(value: float, scale: float = 1e7) -> int | None:
    return round(value * scale) if math.isfinite(value) else None


class MissionService:
    """Mission upload, download, clear and set-current. Pure: every call takes `now` (s)."""

    def __init__(self, vehicle: VehicleApi, outbox: Outbox,
                 notify: Callable[[Partner, StatusText], None],
                 limits: Callable[[], MissionLimits]) -> None:
        self._vehicle = vehicle
        self._outbox = outbox
        self._notify = notify
        self._limits = limits
        self._state = UploadState.IDLE
        self._upload: _Upload | None = None
        self._final_ack: _FinalAck | None = None
        self._id_cache: tuple[int, int] | None = None

    def mission_id(self) -> int:
        """Opaque id of the stored mission (cached per mission_version)."""
        version = self._vehicle.mission_version()
        if self._id_cache is None or self._id_cache[0] != version:
            self._id_cache = (version, mission_opaque_id(self._vehicle.mission_items()))
        return self._id_cache[1]

    # Messages in.

    def on_count(self, partner: Partner, count: int, mission_type: int, now: float) -> None:
        """MISSION_COUNT."""
        if mission_type != MISSION_TYPE_MISSION:
            self._ack(partner, MissionResult.UNSUPPORTED, mission_type)
            return
        self._dispatch(UploadInput.COUNT, _Event(partner, now, count=count))

    def on_item(self, partner: Partner, message: Any, now: float) -> None:
        """MISSION_ITEM_INT or MISSION_ITEM."""
        if message.mission_type != MISSION_TYPE_MISSION:
            return
        item, refusal = item_from_message(message)
        self._dispatch(UploadInput.ITEM, _Event(partner, now, item=item, refusal=refusal,
                                                seq=message.seq))

    def on_clear_all(self, partner: Partner, mission_type: int, now: float) -> None:
        """MISSION_CLEAR_ALL."""
        if mission_type in (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY):
            self._ack(partner, MissionResult.ACCEPTED, mission_type)
        elif mission_type in (MISSION_TYPE_MISSION, MISSION_TYPE_ALL):
            self._dispatch(UploadInput.CLEAR_ALL, _Event(partner, now, mission_type=mission_type))
        else:
            self._ack(partner, MissionResult.UNSUPPORTED, mission_type)

    def on_ack(self, partner: Partner, result: int, mission_type: int, now: float) -> None:
        """MISSION_ACK from a ground station: the end of a download, or a cancel."""
        if mission_type == MISSION_TYPE_MISSION and result == MissionResult.OPERATION_CANCELLED:
            self._dispatch(UploadInput.CANCEL, _Event(partner, now))

    def on_request_list(self, partner: Partner, mission_type: int) -> None:
        """MISSION_REQUEST_LIST: the count (and opaque id) of what is stored."""
        if mission_type == MISSION_TYPE_MISSION:
            count, opaque_id = len(self._vehicle.mission_items()), self.mission_id()
        elif mission_type in (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY):
            count, opaque_id = 0, 0
        else:
            self._ack(partner, MissionResult.UNSUPPORTED, mission_type)
            return
        self._outbox.reply(partner, MissionCountExt(
            count=count, target_system=partner.system_id, target_component=partner.component_id,
            mission_type=mission_type, opaque_id=opaque_id))

    def on_request(self, partner: Partner, seq: int, mission_type: int) -> None:
        """MISSION_REQUEST_INT, or MISSION_REQUEST from an old client: MISSION_ITEM_INT(seq)."""
        if mission_type != MISSION_TYPE_MISSION:
            self._ack(partner, MissionResult.UNSUPPORTED, mission_type)
            return
        items = self._vehicle.mission_items()
        if not 0 <= seq < len(items):
            self._ack(partner, MissionResult.INVALID_SEQUENCE, mission_type)
            return
        item = items[seq]
        self._outbox.reply(partner, mavlink.MAVLink_mission_item_int_message(
            partner.system_id, partner.component_id, item.seq, item.frame, item.command,
            item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4,
            item.x, item.y, item.z, MISSION_TYPE_MISSION))

    def on_set_current(self, partner: Partner, seq: int) -> None:
        """MISSION_SET_CURRENT (the legacy message); MISSION_CURRENT follows from the status."""
        decision = self._vehicle.set_mission_current(seq)
        if not decision.accepted:
            self._notify(partner, StatusText(Severity.WARNING, decision.reason))

    # Timers.

    def poll(self, now: float) -> None:
        """Fire the upload timer if it is due; forget a remembered final ACK once stale."""
        if self._final_ack is not None and now >= self._final_ack.until:
            self._final_ack = None
        if self._upload is not None and now >= self._upload.deadline:
            self._dispatch(UploadInput.TIMEOUT, _Event(self._upload.owner, now))

    def next_deadline(self) -> float | None:
        """The upload timer, or when the remembered final ACK expires, s."""
        times = [t for t in (
            None if self._upload is None else self._upload.deadline,
            None if self._final_ack is None else self._final_ack.until,
        ) if t is not None]
        return min(times, default=None)

    def forget_channel(self, channel: object) -> None:
        """A channel went away: end a transfer it owned (nothing is sent, old mission kept)."""
        if self._upload is not None and self._upload.owner.channel == channel:
            self._end()
        if self._final_ack is not None and self._final_ack.owner.channel == channel:
            self._final_ack = None

    # The state machine.

    def _dispatch(self, kind: UploadInput, event: _Event) -> None:
        if self._upload is not None and event.partner != self._upload.owner:
            kind = _OTHER[kind]
        action = TRANSITIONS.get((self._state, kind))
        if action is None:
            raise LocalLinkError(f"mission upload: no transition for {self._state} on {kind}")
        action(self, event)

    def _start(self, event: _Event) -> None:
        self._end()
        if event.count == 0:
            self._clear(event)
            return
        if event.count > MISSION_CAPACITY:
            self._ack(event.partner, MissionResult.NO_SPACE)
            self._notify(event.partner, StatusText(
                Severity.WARNING, f"mission of {event.count} items: at most {MISSION_CAPACITY}"))
            return
        self._upload = _Upload(owner=event.partner, count=event.count, limits=self._limits())
        self._state = UploadState.RECEIVING
        self._request_next(event.now)

    def _item(self, event: _Event) -> None:
        upload = self._upload
        assert upload is not None
        expected = len(upload.items)
        if event.seq != expected:
            self._request_next(event.now, retry=False)
            return
        check = (event.refusal if event.item is None or event.refusal is not None
                 else _verdict(event.item, upload))
        if check is not None:
            self._fail(upload.owner, check)
            return
        assert event.item is not None
        upload.items.append(event.item)
        upload.retries = 0
        if len(upload.items) < upload.count:
            self._request_next(event.now)
            return
        self._finish(upload, event.now)

    def _finish(self, upload: _Upload, now: float) -> None:
        items = tuple(upload.items)
        self._end()
        decision = self._vehicle.replace_mission(items)
        if not decision.accepted:
            self._fail(upload.owner, (MissionResult.DENIED, decision.reason))
            return
        opaque_id = mission_opaque_id(items)
        self._ack(upload.owner, MissionResult.ACCEPTED, opaque_id=opaque_id)
        self._final_ack = _FinalAck(upload.owner, len(items) - 1, opaque_id,
                                    now + FINAL_ACK_MEMORY_S)

    def _late_item(self, event: _Event) -> None:
        final = self._final_ack
        if (final is not None and event.partner == final.owner and event.seq == final.last_seq
                and event.now < final.until):
            self._ack(final.owner, MissionResult.ACCEPTED, opaque_id=final.opaque_id)

    def _clear(self, event: _Event) -> None:
        self._end()
        decision = self._vehicle.replace_mission(())
        mission_type = event.mission_type
        if decision.accepted:
            self._ack(event.partner, MissionResult.ACCEPTED, mission_type,
                      opaque_id=mission_opaque_id(()))
        else:
            self._ack(event.partner, MissionResult.DENIED, mission_type)
            self._notify(event.partner, StatusText(Severity.WARNING, decision.reason))

    def _busy(self, event: _Event) -> None:
        self._ack(event.partner, MissionResult.DENIED)
        self._notify(event.partner, StatusText(Severity.WARNING,
                                               "mission upload by another ground station"))

    def _cancel(self, event: _Event) -> None:
        self._end()

    def _timeout(self, event: _Event) -> None:
        upload = self._upload
        assert upload is not None
        if upload.retries >= MAX_RETRIES:
            self._end()
            self._ack(upload.owner, MissionResult.OPERATION_CANCELLED)
            self._notify(upload.owner, StatusText(
                Severity.WARNING, f"mission upload timed out at item {len(upload.items)}"))
            return
        upload.retries += 1
        self._request_next(event.now)

    def _ignore(self, event: _Event) -> None:
        return

    # Helpers.

    def _request_next(self, now: float, retry: bool = True) -> None:
        upload = self._upload
        assert upload is not None
        seq = len(upload.items)
        if retry:
            upload.deadline = now + (FIRST_REQUEST_TIMEOUT_S if seq == 0 else ITEM_TIMEOUT_S)
        self._outbox.reply(upload.owner, mavlink.MAVLink_mission_request_int_message(
            upload.owner.system_id, upload.owner.component_id, seq, MISSION_TYPE_MISSION))

    def _fail(self, owner: Partner, refusal: tuple[MissionResult, str]) -> None:
        result, reason = refusal
        self._end()
        self._ack(owner, result)
        self._notify(owner, StatusText(Severity.WARNING, reason))

    def _end(self) -> None:
        self._upload = None
        self._state = UploadState.IDLE

    def _ack(self, partner: Partner, result: MissionResult,
             mission_type: int = MISSION_TYPE_MISSION, opaque_id: int = 0) -> None:
        self._outbox.reply(partner, MissionAckExt(
            target_system=partner.system_id, target_component=partner.component_id,
            type=int(result), mission_type=mission_type, opaque_id=opaque_id))


def _verdict(item: MissionItem, upload: _Upload) -> tuple[MissionResult, str] | None:
    check = check_item(item, upload.count, upload.limits)
    return None if check.accepted else (check.result, check.reason)


_OTHER: dict[UploadInput, UploadInput] = {
    UploadInput.COUNT: UploadInput.COUNT_OTHER,
    UploadInput.ITEM: UploadInput.ITEM_OTHER,
    UploadInput.CLEAR_ALL: UploadInput.CLEAR_ALL_OTHER,
    UploadInput.CANCEL: UploadInput.CANCEL_OTHER,
    UploadInput.TIMEOUT: UploadInput.TIMEOUT,
}

_Action = Callable[[MissionService, _Event], None]

TRANSITIONS: dict[tuple[UploadState, UploadInput], _Action] = {
    (UploadState.IDLE, UploadInput.COUNT): MissionService._start,
    (UploadState.IDLE, UploadInput.ITEM): MissionService._late_item,
    (UploadState.IDLE, UploadInput.CLEAR_ALL): MissionService._clear,
    (UploadState.IDLE, UploadInput.CANCEL): MissionService._ignore,
    (UploadState.RECEIVING, UploadInput.COUNT): MissionService._start,
    (UploadState.RECEIVING, UploadInput.ITEM): MissionService._item,
    (UploadState.RECEIVING, UploadInput.CLEAR_ALL): MissionService._clear,
    (UploadState.RECEIVING, UploadInput.CANCEL): MissionService._cancel,
    (UploadState.RECEIVING, UploadInput.TIMEOUT): MissionService._timeout,
    (UploadState.RECEIVING, UploadInput.COUNT_OTHER): MissionService._busy,
    (UploadState.RECEIVING, UploadInput.ITEM_OTHER): MissionService._ignore,
    (UploadState.RECEIVING, UploadInput.CLEAR_ALL_OTHER): MissionService._busy,
    (UploadState.RECEIVING, UploadInput.CANCEL_OTHER): MissionService._ignore,
}
"""Every (state, input) pair that can occur. IDLE has no timer and no owner, so TIMEOUT and
the *_OTHER inputs cannot reach it."""
