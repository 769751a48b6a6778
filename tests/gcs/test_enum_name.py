"""enum_name, the one spelling of a MAVLink enum value for people (gcs_scripts and sitl use it)."""

from __future__ import annotations

from gcs_scripts.link import enum_name


def test_known_values_by_their_dialect_name_unknown_ones_by_number() -> None:
    assert enum_name("MAV_RESULT", 0) == "MAV_RESULT_ACCEPTED"
    assert enum_name("MAV_CMD", 400) == "MAV_CMD_COMPONENT_ARM_DISARM"
    assert enum_name("MAV_RESULT", 99) == "MAV_RESULT(99)"
    assert enum_name("NO_SUCH_ENUM", 1) == "NO_SUCH_ENUM(1)"
