"""The daemon's configuration: what the command line names, parsed into frozen values.

Ground-station URLs use pymavlink's spelling (`udpout:HOST:PORT`, `udpin:HOST:PORT`,
`tcpin:HOST:PORT`) so that a command line written for MAVProxy or `mavutil` reads the same here.
pymavlink's `udp:` and `tcp:` are refused with a hint rather than guessed at: `udp:` means "listen"
in mavutil but "send" in some other tools, and `tcp:` (connect out) is a client, not a vehicle.

Default directories follow the XDG base-directory convention, so that parameters set in one run
are found by the next wherever the daemon is started from: parameters and the mission in
`$XDG_DATA_HOME/reefglider` (`~/.local/share/reefglider`), logs in
`$XDG_STATE_HOME/reefglider/logs` (`~/.local/state/reefglider/logs`).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from autopilot.errors import AutopilotError

DEFAULT_BAUD = 115200
DEFAULT_GCS_URL = "udpout:127.0.0.1:14550"  # where QGroundControl listens
DEFAULT_LOG_FILE_MB = 200.0  # a new run folder after about 2.5 hours of log.bin
DEFAULT_LOG_MAX_MB = 2000.0  # about 25 hours of log.bin at 1.3 MB/min
DEFAULT_LOG_RATE_KB_S = 200.0


SIGNING_KEY_FILE = "signing.key"
"""The signing key file's name in the data directory (without --signing-key)."""


class ConfigError(AutopilotError):
    """A command-line value that cannot be used; the message says which and why."""


class GcsTransport(enum.Enum):
    """How a ground-station URL reaches its peers."""

    UDPOUT = "udpout"  # send to HOST:PORT; replies come back to our ephemeral port
    UDPIN = "udpin"  # listen on HOST:PORT; each remote address is its own channel
    TCPIN = "tcpin"  # listen on HOST:PORT; each accepted connection is its own channel


@dataclass(frozen=True, slots=True)
class GcsUrl:
    """One `--gcs` URL.

    Attributes:
        transport: udpout, udpin or tcpin.
        host: address to send to (udpout) or bind to (udpin, tcpin).
        port: UDP/TCP port; 0 for udpin/tcpin binds an ephemeral port.
    """

    transport: GcsTransport
    host: str
    port: int

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.transport.value}:{host}:{self.port}"


@dataclass(frozen=True, slots=True)
class SerialSpec:
    """The `--serial DEVICE[:BAUD]` value.

    Attributes:
        device: path of the serial device (e.g. /dev/ttyACM0, or a pty for SITL).
        baud: line rate in bit/s (USB CDC ignores it).
    """

    device: str
    baud: int = DEFAULT_BAUD


@dataclass(frozen=True, slots=True)
class Config:
    """Everything the daemon is started with.

    Attributes:
        serial: the MCU's serial device.
        gcs: ground-station URLs, at least one.
        vehicle_file: vehicle TOML file, or None for the packaged default.
        vehicle_overlays: vehicle-file overlays on top of it (`load_vehicle`), in order.
        data_dir: where parameters and the stored mission live.
        log_dir: parent of the per-run log folders.
        system_id: MAVLink system id of the vehicle (1..254).
        mcu_timeout_s: wall-clock silence of the MCU link after which it counts as lost (s).
        signing_key_file: the MAVLink 2 signing key file, or None for `signing.key` in the
            data directory (`runtime.signing_files`).
        log_max_mb: cap on the run folders under log_dir together, MB (None: no cap); the
            oldest runs are removed first, never the current one.
        log_file_mb: the size at which a boot's logs go on in a new run folder, MB (inf:
            one folder per boot, however long).
        log_rate_kb_s: the most log download over MAVLink may take, per ground station, kB/s
            (it slows down by itself when the ground station loses data).
        realtime_priority: SCHED_FIFO priority to run at (`runtime.scheduling`), or None for
            the normal policy.
    """

    serial: SerialSpec
    gcs: tuple[GcsUrl, ...]
    data_dir: Path
    log_dir: Path
    vehicle_file: Path | None = None
    system_id: int = 1
    mcu_timeout_s: float = 0.3
    signing_key_file: Path | None = None
    vehicle_overlays: tuple[Path, ...] = ()
    log_max_mb: float | None = DEFAULT_LOG_MAX_MB
    log_file_mb: float = DEFAULT_LOG_FILE_MB
    log_rate_kb_s: float = DEFAULT_LOG_RATE_KB_S
    realtime_priority: int | None = None

    @property
    def signing_key_path(self) -> Path:
        """The key file in use."""
        return self.data_dir / SIGNING_KEY_FILE if self.signing_key_file is None \
            else self.signing_key_file


_HINTS = {
    "udp": "pymavlink's 'udp:' is ambiguous; write udpin:HOST:PORT or udpout:HOST:PORT",
    "tcp": "'tcp:' connects out as a client; the vehicle listens: write tcpin:HOST:PORT",
}


def parse_gcs_url(text: str) -> GcsUrl:
    """Parse one ground-station URL.

    Args:
        text: e.g. "udpout:127.0.0.1:14550", "udpin:0.0.0.0:14550", "tcpin:[::1]:5760".

    Returns:
        The parsed URL.

    Raises:
        ConfigError: unknown scheme, missing host or port, port not a number or out of range.
    """
    scheme, sep, rest = text.partition(":")
    if not sep:
        raise ConfigError(f"GCS URL {text!r}: expected udpout:HOST:PORT, udpin:HOST:PORT "
                          "or tcpin:HOST:PORT")
    if scheme in _HINTS:
        raise ConfigError(f"GCS URL {text!r}: {_HINTS[scheme]}")
    try:
        transport = GcsTransport(scheme)
    except ValueError:
        raise ConfigError(
            f"GCS URL {text!r}: unknown scheme {scheme!r} (use udpout, udpin or tcpin)"
        ) from None
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise ConfigError(f"GCS URL {text!r}: expected {scheme}:HOST:PORT")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not port_text.isdigit():
        raise ConfigError(f"GCS URL {text!r}: port {port_text!r} is not a number")
    port = int(port_text)
    lowest = 1 if transport is GcsTransport.UDPOUT else 0
    if not lowest <= port <= 65535:
        raise ConfigError(f"GCS URL {text!r}: port {port} outside {lowest}..65535")
    return GcsUrl(transport, host, port)


def parse_serial_spec(text: str) -> SerialSpec:
    """Parse `DEVICE[:BAUD]`.

    Args:
        text: e.g. "/dev/ttyACM0", "/dev/ttyUSB0:57600".

    Returns:
        The device and baud rate (115200 when not given).

    Raises:
        ConfigError: empty device, or a baud rate that is not a positive integer.
    """
    device, sep, baud_text = text.rpartition(":")
    if not sep:
        device, baud_text = text, ""
    if not device:
        raise ConfigError(f"serial {text!r}: no device path")
    if not baud_text:
        return SerialSpec(device)
    if not baud_text.isdigit() or int(baud_text) <= 0:
        raise ConfigError(f"serial {text!r}: baud rate {baud_text!r} is not a positive integer")
    return SerialSpec(device, int(baud_text))


def parse_system_id(text: str) -> int:
    """Parse `--sysid` (255 is left to ground stations, as MAVLink convention has it).

    Raises:
        ConfigError: not an integer in 1..254.
    """
    if not text.isdigit() or not 1 <= int(text) <= 254:
        raise ConfigError(f"system id {text!r}: expected an integer in 1..254")
    return int(text)


MCU_TIMEOUT_RANGE_S = (0.1, 10.0)
"""Allowed `--mcu-timeout`, s. The default 0.3 s is 15 missed ticks: shorter (0.1 s) tripped the
failsafe on a loaded 2-core machine whenever a process was descheduled; longer would leave the core
unaware for most of the 0.5 s after which the MCU's own watchdog surfaces the vehicle anyway."""


def parse_mcu_timeout(text: str) -> float:
    """Parse `--mcu-timeout` (seconds of MCU-link silence before the link counts as lost).

    Raises:
        ConfigError: not a number within MCU_TIMEOUT_RANGE_S.
    """
    low, high = MCU_TIMEOUT_RANGE_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not low <= value <= high:
        raise ConfigError(f"MCU timeout {text!r}: expected seconds from {low:g} to {high:g}")
    return value


def _megabytes_or_none(text: str, what: str) -> float | None:
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 1.0 <= value < math.inf:
        raise ConfigError(f"{what} {text!r}: expected megabytes (at least 1) or 'none'")
    return value


def parse_log_max_mb(text: str) -> float | None:
    """Parse `--log-max-mb` (MB; "none" for no cap).

    Raises:
        ConfigError: neither "none" nor a number of at least 1.
    """
    return _megabytes_or_none(text, "log cap")


def parse_log_file_mb(text: str) -> float:
    """Parse `--log-file-mb` (MB; "none" for one run folder per boot: an infinite size).

    Raises:
        ConfigError: neither "none" nor a number of at least 1.
    """
    value = _megabytes_or_none(text, "log folder size")
    return math.inf if value is None else value


def log_file_mb(given: float | None, log_max_mb: float | None) -> float:
    """The size at which a boot's logs go on in a new run folder, MB.

    The current folder is never removed, so a cap holds only if it leaves room for the folder
    being written and the one before it: the size is at most half the cap.

    Args:
        given: `--log-file-mb` as parsed, or None when it was not given (then
            DEFAULT_LOG_FILE_MB, or half the cap when that is smaller).
        log_max_mb: `--log-max-mb` as parsed (None: no cap).

    Raises:
        ConfigError: a size given above half the cap.
    """
    half_cap = math.inf if log_max_mb is None else log_max_mb / 2
    if given is None:
        return min(DEFAULT_LOG_FILE_MB, half_cap)
    if given > half_cap:
        shown = "none" if math.isinf(given) else f"{given:g}"
        raise ConfigError(f"--log-file-mb {shown} with --log-max-mb {log_max_mb:g}: a long "
                          f"boot would outgrow the cap; give --log-file-mb at most "
                          f"{half_cap:g} (half the cap), or --log-max-mb none")
    return given


def parse_log_rate(text: str) -> float:
    """Parse `--log-rate` (kB/s of log download per ground station).

    Raises:
        ConfigError: not a number from 1 to 100000.
    """
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 1.0 <= value <= 100_000.0:
        raise ConfigError(f"log rate {text!r}: expected kB/s from 1 to 100000")
    return value


def parse_realtime_priority(text: str) -> int:
    """The `--realtime PRIORITY` value: a SCHED_FIFO priority, 1..99."""
    try:
        priority = int(text)
    except ValueError:
        raise ConfigError(f"real-time priority {text!r} is not a whole number") from None
    if not 1 <= priority <= 99:
        raise ConfigError(f"real-time priority {priority} is outside 1..99 (ArduPilot's Linux "
                          "boards run their main loop at 12)")
    return priority


def default_data_dir(environ: Mapping[str, str]) -> Path:
    """`$XDG_DATA_HOME/reefglider`, or `~/.local/share/reefglider`."""
    base = environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "reefglider"


def default_log_dir(environ: Mapping[str, str]) -> Path:
    """`$XDG_STATE_HOME/reefglider/logs`, or `~/.local/state/reefglider/logs`."""
    base = environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "reefglider" / "logs"
