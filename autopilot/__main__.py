"""`reefglider-autopilot` / `python -m autopilot`: argv -> Config, then the daemon's event loop."""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

from autopilot.errors import AutopilotError
from autopilot.runtime import daemon
from autopilot.runtime.config import (
    DEFAULT_GCS_URL,
    DEFAULT_LOG_FILE_MB,
    DEFAULT_LOG_MAX_MB,
    DEFAULT_LOG_RATE_KB_S,
    Config,
    ConfigError,
    GcsUrl,
    SerialSpec,
    default_data_dir,
    default_log_dir,
    log_file_mb,
    parse_gcs_url,
    parse_log_file_mb,
    parse_log_max_mb,
    parse_log_rate,
    parse_mcu_timeout,
    parse_realtime_priority,
    parse_serial_spec,
    parse_system_id,
)
from autopilot.runtime.teensy_port import PortNotFound, find_teensy_port

T = TypeVar("T")


def _argument(parse: Callable[[str], T]) -> Callable[[str], T]:
    """Wrap a config parser so that argparse shows its message verbatim."""

    def convert(text: str) -> T:
        try:
            return parse(text)
        except ConfigError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    return convert


def parse_args(argv: Sequence[str], environ: Mapping[str, str]) -> Config:
    """The command line as a Config (argparse prints usage and exits 2 on a bad value)."""
    parser = argparse.ArgumentParser(
        prog="reefglider-autopilot",
        description="The ReefGlider autopilot daemon: the MCU on a serial port, ground stations "
                    "over MAVLink 2.")
    parser.add_argument("--serial", required=True, metavar="DEVICE[:BAUD]",
                        type=_argument(parse_serial_spec),
                        help="the MCU's serial device, e.g. /dev/reefglider-mcu (the udev rule's "
                             "name), /dev/ttyACM0 or /dev/ttyUSB0:115200; auto: the one Teensy "
                             "(USB 16c0:0483) plugged in")
    parser.add_argument("--gcs", action="append", metavar="URL",
                        type=_argument(parse_gcs_url),
                        help=f"ground-station link, repeatable: udpout:HOST:PORT, "
                             f"udpin:HOST:PORT or tcpin:HOST:PORT (default {DEFAULT_GCS_URL})")
    parser.add_argument("--vehicle", type=Path, metavar="FILE",
                        help="vehicle TOML file (default: the packaged ReefGlider)")
    parser.add_argument("--vehicle-overlay", type=Path, metavar="FILE", action="append",
                        default=[],
                        help="vehicle-file overlay on top of --vehicle, repeatable (e.g. what "
                             "`reefglider-gcs identify` wrote)")
    parser.add_argument("--data-dir", type=Path, metavar="DIR",
                        default=default_data_dir(environ),
                        help="parameters and the stored mission (default: %(default)s)")
    parser.add_argument("--log-dir", type=Path, metavar="DIR",
                        default=default_log_dir(environ),
                        help="one folder per run with gcs.tlog and log.bin "
                             "(default: %(default)s)")
    parser.add_argument("--sysid", default=1, metavar="N",
                        type=_argument(parse_system_id),
                        help="MAVLink system id, 1..254 (default: 1)")
    parser.add_argument("--mcu-timeout", default=0.3, metavar="S",
                        type=_argument(parse_mcu_timeout),
                        help="seconds of silence on the MCU link before it counts as lost and "
                             "the MCU-link failsafe acts (default: 0.3, fifteen 50 Hz frames; "
                             "the SITL runner passes more, since a descheduled simulator is "
                             "not a lost link)")
    parser.add_argument("--signing-key", type=Path, metavar="FILE",
                        help="MAVLink 2 signing key: a passphrase (its SHA-256, as MAVProxy's "
                             "'signing setup') or 64 hex digits; mode 0600, owned by you. With "
                             "a key, unsigned packets are refused (default: signing.key in the "
                             "data directory, if it exists; SETUP_SIGNING writes it)")
    parser.add_argument("--log-max-mb", default=DEFAULT_LOG_MAX_MB, metavar="MB",
                        type=_argument(parse_log_max_mb),
                        help="cap on the run folders in --log-dir together: the oldest runs are "
                             "removed first, never the current one; 'none' for no cap "
                             "(default: %(default)g)")
    parser.add_argument("--log-file-mb", metavar="MB", type=_argument(parse_log_file_mb),
                        help="when a boot's logs (log.bin, gcs.tlog, pm.jsonl) reach this size, "
                             "they go on in a new run folder, so the cap can remove a long "
                             "dive's oldest hours; at most half of --log-max-mb; 'none' for one "
                             f"folder per boot (default: {DEFAULT_LOG_FILE_MB:g}, or half the "
                             "cap when smaller)")
    parser.add_argument("--log-rate", default=DEFAULT_LOG_RATE_KB_S, metavar="KB/S",
                        type=_argument(parse_log_rate),
                        help="log download over MAVLink, per ground station "
                             "(default: %(default)g kB/s)")
    parser.add_argument("--realtime", metavar="PRIORITY", type=_argument(parse_realtime_priority),
                        help="run the control loop on SCHED_FIFO at this priority, 1..99, ahead "
                             "of every normal process (needs CAP_SYS_NICE or LimitRTPRIO; "
                             "refused: said in the log, and it runs at normal priority; "
                             "default: the normal policy)")
    args = parser.parse_args(list(argv))
    serial: SerialSpec = args.serial
    if serial.device == "auto":
        try:
            serial = replace(serial, device=find_teensy_port())
        except PortNotFound as err:
            parser.error(str(err))
    try:
        file_mb = log_file_mb(args.log_file_mb, args.log_max_mb)
    except ConfigError as err:
        parser.error(str(err))
    gcs: list[GcsUrl] = args.gcs or [parse_gcs_url(DEFAULT_GCS_URL)]
    return Config(serial=serial, gcs=tuple(gcs), data_dir=args.data_dir, log_dir=args.log_dir,
                  vehicle_file=args.vehicle, system_id=args.sysid,
                  mcu_timeout_s=args.mcu_timeout, signing_key_file=args.signing_key,
                  log_max_mb=args.log_max_mb, log_file_mb=file_mb,
                  log_rate_kb_s=args.log_rate, vehicle_overlays=tuple(args.vehicle_overlay),
                  realtime_priority=args.realtime)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status: 0 after SIGINT/SIGTERM or a shutdown request, 1 when
    the daemon cannot start (vehicle file, a GCS address in use, MAV_IGNORE_CRC set in the
    environment) or its control path failed, 2 for a bad command line (from argparse)."""
    config = parse_args(sys.argv[1:] if argv is None else argv, os.environ)
    logging.basicConfig(level=logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        return asyncio.run(daemon.run(config))
    except (AutopilotError, OSError) as err:
        logging.getLogger("autopilot").error("cannot run: %s", err)
        return 1


if __name__ == "__main__":
    sys.exit(main())
