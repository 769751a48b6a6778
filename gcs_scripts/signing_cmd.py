"""`reefglider-gcs signing setup|remove|keyfile`, and `--signing-key FILE` for every tool.

MAVLink 2 signing as MAVProxy's `signing` module does it: the key is the SHA-256 of a
passphrase, SETUP_SIGNING carries it (and the current timestamp) to the vehicle, and from then
on this link signs what it sends (pymavlink's signing).

- `signing setup PASSPHRASE` sends SETUP_SIGNING with the passphrase's key and waits for the
  vehicle's answer (a STATUSTEXT); with `--signing-key` the request itself is signed with that
  (old) key, which a vehicle that already signs needs.
- `signing remove --signing-key FILE` sends the all-zero key, signed: the vehicle accepts a
  removal only over a signed link.
- `signing keyfile PASSPHRASE -o FILE` writes the key as 64 hex digits, mode 0600: the file
  `--signing-key` takes here and the daemon's `--signing-key` takes.

A key file holds one line: 64 hex digits (the key) or a passphrase (its SHA-256); it must not be
readable by others.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import stat
import time
from pathlib import Path

from gcs_scripts.link import GcsError, Link

KEY_LENGTH = 32
SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01, the zero of the signing timestamp
_HEX = frozenset("0123456789abcdefABCDEF")
_ACCEPTED = ("signing: key set", "signing: off", "signing: already off")
_REFUSED = ("signing: key not changed", "signing: remove only", "signing: the key")


def key_from_passphrase(passphrase: str) -> bytes:
    """SHA-256 of the passphrase, as MAVProxy's `signing setup` and QGroundControl."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def read_key_file(path: Path) -> bytes:
    """The key in a key file.

    Raises:
        GcsError: missing, readable or writable by others, or empty.
    """
    try:
        mode = path.stat().st_mode
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise GcsError(f"signing key {path}: {exc}") from exc
    if mode & 0o077:
        raise GcsError(f"signing key {path} has mode {stat.S_IMODE(mode):04o}: others may read "
                       f"it; chmod 600 {path}")
    line = lines[0].strip() if lines else ""
    if not line:
        raise GcsError(f"signing key {path} is empty")
    if len(line) == 2 * KEY_LENGTH and set(line) <= _HEX:
        return bytes.fromhex(line)
    return key_from_passphrase(line)


def signing_key(args: argparse.Namespace) -> bytes | None:
    """The key of `--signing-key FILE`, or None."""
    path: Path | None = getattr(args, "signing_key", None)
    return None if path is None else read_key_file(path)


def _send_setup(args: argparse.Namespace, key: bytes, timestamp: int) -> str:
    """SETUP_SIGNING to the vehicle; returns its answer. Signs with the new key from then on
    when one is set (the answer comes signed with it)."""
    link = Link(args.connect, args.source_system, args.timeout, signing_key(args))
    with link:
        vehicle = link.wait_vehicle()
        link.mav.setup_signing_send(vehicle.system, vehicle.component, list(key), timestamp)
        link.sign_with(None if key == bytes(KEY_LENGTH) else key)
        deadline = link.deadline()
        seen = len(link.statustexts)
        while True:
            for _severity, text in link.statustexts[seen:]:
                if text.startswith(_ACCEPTED):
                    return text
                if text.startswith(_REFUSED):
                    raise GcsError(f"the vehicle refused: {text}")
            seen = len(link.statustexts)
            if link.receive(["STATUSTEXT"], deadline) is None:
                raise GcsError(f"no answer to SETUP_SIGNING within {args.timeout:g} s (a "
                               f"vehicle that signs needs the request signed: --signing-key)")


def run_setup(args: argparse.Namespace) -> int:
    """Set the vehicle's key from a passphrase."""
    timestamp = int((time.time() - SIGNING_EPOCH_UNIX_S) * 1e5)
    print(_send_setup(args, key_from_passphrase(args.passphrase), timestamp))
    return 0


def run_remove(args: argparse.Namespace) -> int:
    """Turn signing off on the vehicle (over a signed link)."""
    if args.signing_key is None:
        raise GcsError("the vehicle removes its key only over a signed link: give --signing-key")
    print(_send_setup(args, bytes(KEY_LENGTH), 0))
    return 0


def run_keyfile(args: argparse.Namespace) -> int:
    """Write a key file (64 hex digits, mode 0600)."""
    path: Path = args.output
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as out:
        os.fchmod(out.fileno(), 0o600)
        out.write(key_from_passphrase(args.passphrase).hex() + "\n")
    print(f"key written to {path} (mode 0600)")
    return 0


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser],
                common: argparse.ArgumentParser) -> None:
    """Register `signing setup|remove|keyfile`."""
    signing = sub.add_parser("signing", help="MAVLink 2 signing: set or remove the vehicle's key",
                             description="MAVLink 2 signing, as MAVProxy's signing module.")
    verbs = signing.add_subparsers(dest="verb", required=True, metavar="VERB")
    setup = verbs.add_parser("setup", parents=[common], help="set the key from a passphrase",
                             description="Send SETUP_SIGNING with SHA-256(PASSPHRASE).",
                             epilog="example: reefglider-gcs signing setup 'my reef passphrase'")
    setup.add_argument("passphrase", metavar="PASSPHRASE")
    setup.set_defaults(func=run_setup)
    remove = verbs.add_parser("remove", parents=[common], help="turn signing off (signed)",
                              description="Send SETUP_SIGNING with the all-zero key, signed.",
                              epilog="example: reefglider-gcs signing remove --signing-key k")
    remove.set_defaults(func=run_remove)
    keyfile = verbs.add_parser("keyfile", help="write a key file (mode 0600) from a passphrase",
                               description="Write SHA-256(PASSPHRASE) as 64 hex digits.")
    keyfile.add_argument("passphrase", metavar="PASSPHRASE")
    keyfile.add_argument("-o", "--output", type=Path, required=True, metavar="FILE")
    keyfile.set_defaults(func=run_keyfile)
