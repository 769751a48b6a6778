"""What the endpoint asks of the runtime, drained from `GcsEndpoint.events()` (the signing
events are defined in `gcs.signing`)."""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.protocol.gcs.signing import SignatureRefused, SigningKeyChanged, SigningTimestampDue


@dataclass(frozen=True, slots=True)
class RebootRequested:
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1 = 1; its ACK has already been handed out."""


@dataclass(frozen=True, slots=True)
class ShutdownRequested:
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1 = 2; its ACK has already been handed out."""


@dataclass(frozen=True, slots=True)
class StorageWriteRequested:
    """MAV_CMD_PREFLIGHT_STORAGE asked to write parameters and/or the mission to storage now.

    The command was answered IN_PROGRESS; the runtime writes, then calls
    `GcsEndpoint.finish_command(token, accepted, now)` for the final COMMAND_ACK.

    Attributes:
        token: identifies the pending command.
        params: write the parameters.
        mission: write the mission.
    """

    token: int
    params: bool
    mission: bool


@dataclass(frozen=True, slots=True)
class SystemTimeReceived:
    """A ground station sent SYSTEM_TIME (its wall clock, for a vehicle without GPS time).

    Attributes:
        unix_time_us: the ground station's UNIX time, microseconds.
        now: the endpoint time it arrived, s.
    """

    unix_time_us: int
    now: float


@dataclass(frozen=True, slots=True)
class LogEraseRequested:
    """LOG_ERASE while disarmed: remove every log but the current run's (the runtime says what it
    removed with a STATUSTEXT)."""


EndpointEvent = (RebootRequested | ShutdownRequested | StorageWriteRequested | SystemTimeReceived
                 | SigningKeyChanged | SigningTimestampDue | SignatureRefused | LogEraseRequested)
