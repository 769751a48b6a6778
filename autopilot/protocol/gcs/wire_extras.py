"""Messages and extension fields that pymavlink 2.4.50's ardupilotmega dialect lacks.

The newest pymavlink on the package index (2.4.50) was generated from message definitions that
predate several things ground stations now use: PROTOCOL_VERSION (300) is in no pymavlink
dialect at all, AVAILABLE_MODES (435) and CURRENT_MODE (436) only in `development`/`all`, and
the `opaque_id` extensions of MISSION_COUNT and MISSION_ACK and the `mission_id`, `fence_id`
and `rally_points_id` extensions of MISSION_CURRENT, and TIMESYNC's `target_system` and
`target_component`, are missing everywhere (mavlink common.xml, reference section 4.1).

Each class here packs one such message with the layout of mavlink's XML: base fields sorted by
type size, then extensions in declaration order; the CRC_EXTRA byte is the XML's (the tests
recompute it with pymavlink's own mavparse, or compare it with the `all` dialect). They are
send-only: the vehicle never receives these ids, and a receiver with an older dialect simply
ignores the extension bytes it does not know (pymavlink truncates them).
"""

from __future__ import annotations

import struct
from typing import Any, ClassVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class ExtraMessage(mavlink.MAVLink_message):  # type: ignore[misc]
    """Base of a send-only message packed from a struct layout (`wire_order` names the fields
    in the order they go on the wire)."""

    msg_id: ClassVar[int]
    msg_name: ClassVar[str]
    crc_extra: ClassVar[int]
    layout: ClassVar[struct.Struct]
    wire_order: ClassVar[tuple[str, ...]]

    def __init__(self, **fields: Any) -> None:
        super().__init__(self.msg_id, self.msg_name)
        missing = set(self.wire_order) - set(fields)
        extra = set(fields) - set(self.wire_order)
        if missing or extra:
            raise TypeError(f"{self.msg_name}: missing {sorted(missing)}, unknown {sorted(extra)}")
        self._fieldnames = list(self.wire_order)
        for name, value in fields.items():
            setattr(self, name, value)

    def pack(self, mav: Any, force_mavlink1: bool = False) -> bytes:
        """Encode as a MAVLink 2 frame using `mav`'s ids and sequence number."""
        payload = self.layout.pack(*(getattr(self, name) for name in self.wire_order))
        return bytes(self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1))


class ProtocolVersion(ExtraMessage):
    """PROTOCOL_VERSION (300): version, min_version, max_version (x100), two 8-byte hashes."""

    msg_id = 300
    msg_name = "PROTOCOL_VERSION"
    crc_extra = 217
    layout = struct.Struct("<HHH8s8s")
    wire_order = ("version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash")


class AvailableModes(ExtraMessage):
    """AVAILABLE_MODES (435): one selectable mode, 1-based `mode_index` of `number_modes`."""

    msg_id = 435
    msg_name = "AVAILABLE_MODES"
    crc_extra = 134
    layout = struct.Struct("<IIBBB35s")
    wire_order = ("custom_mode", "properties", "number_modes", "mode_index", "standard_mode",
                  "mode_name")


class CurrentMode(ExtraMessage):
    """CURRENT_MODE (436): the active mode and the one the operator asked for."""

    msg_id = 436
    msg_name = "CURRENT_MODE"
    crc_extra = 193
    layout = struct.Struct("<IIB")
    wire_order = ("custom_mode", "intended_custom_mode", "standard_mode")


class MissionCountExt(ExtraMessage):
    """MISSION_COUNT (44) with its mission_type and opaque_id extensions."""

    msg_id = 44
    msg_name = "MISSION_COUNT"
    crc_extra = 221
    layout = struct.Struct("<HBBBI")
    wire_order = ("count", "target_system", "target_component", "mission_type", "opaque_id")


class MissionAckExt(ExtraMessage):
    """MISSION_ACK (47) with its mission_type and opaque_id extensions."""

    msg_id = 47
    msg_name = "MISSION_ACK"
    crc_extra = 153
    layout = struct.Struct("<BBBBI")
    wire_order = ("target_system", "target_component", "type", "mission_type", "opaque_id")


class MissionCurrentExt(ExtraMessage):
    """MISSION_CURRENT (42) with every extension: total, state, mode and the three plan ids."""

    msg_id = 42
    msg_name = "MISSION_CURRENT"
    crc_extra = 28
    layout = struct.Struct("<HHBBIII")
    wire_order = ("seq", "total", "mission_state", "mission_mode", "mission_id", "fence_id",
                  "rally_points_id")


class TimesyncExt(ExtraMessage):
    """TIMESYNC (111) with its target_system and target_component extensions (a reply is
    addressed to the component that asked)."""

    msg_id = 111
    msg_name = "TIMESYNC"
    crc_extra = 34
    layout = struct.Struct("<qqBB")
    wire_order = ("tc1", "ts1", "target_system", "target_component")
