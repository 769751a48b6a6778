"""The signing key file and the signing timestamp file (MAVLink 2 signing, `gcs.signing`).

The key file is `--signing-key FILE`, or `signing.key` in the data directory. It holds one line:
64 hexadecimal digits (the key itself, as the daemon writes it after a SETUP_SIGNING), or a
passphrase, whose SHA-256 is the key, as MAVProxy's `signing setup PASSPHRASE` and
QGroundControl derive it (a passphrase of exactly 64 hex digits is read as a key). It must be a
regular file owned by the user running the daemon and readable by nobody else (mode 0600 or
stricter), or the daemon refuses to start: a key others can read signs nothing. No file means
no signing. SETUP_SIGNING replaces it (written atomically, mode 0600); `signing remove` deletes
it.

The timestamp file, `signing_timestamp.json` in the data directory, holds the last saved signing
timestamp, written atomically when the endpoint says it is due; a damaged one is moved aside
and counts as 0 (the wall clock then decides, see `boot_timestamp`).
"""

from __future__ import annotations

import json
import logging
import os
import stat
from pathlib import Path

from autopilot.protocol.gcs.signing import KEY_LENGTH, key_from_passphrase
from autopilot.runtime.config import ConfigError
from autopilot.runtime.storage import DataStore, atomic_write

logger = logging.getLogger(__name__)

TIMESTAMP_FILE = "signing_timestamp.json"
_HEX_DIGITS = frozenset("0123456789abcdefABCDEF")


def read_key(path: Path) -> bytes | None:
    """The key in `path`, or None when there is no such file.

    Raises:
        ConfigError: the file is not a regular file, is not the user's, can be read or written
            by others, cannot be read, or is empty.
    """
    try:
        info = path.stat()
    except FileNotFoundError:
        logger.info("no signing key at %s: MAVLink signing off", path)
        return None
    except OSError as err:
        raise ConfigError(f"signing key {path}: {err.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"signing key {path} is not a regular file")
    if info.st_uid != os.getuid():
        raise ConfigError(f"signing key {path} is owned by uid {info.st_uid}, not by this user "
                          f"(uid {os.getuid()})")
    if info.st_mode & 0o077:
        raise ConfigError(f"signing key {path} has mode {stat.S_IMODE(info.st_mode):04o}: "
                          f"others may read it; chmod 600 {path}")
    try:
        text = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"signing key {path} cannot be read: {err}") from None
    line = text[0].strip() if text else ""
    if not line:
        raise ConfigError(f"signing key {path} is empty: write a passphrase or 64 hex digits")
    if len(line) == 2 * KEY_LENGTH and set(line) <= _HEX_DIGITS:
        return bytes.fromhex(line)
    return key_from_passphrase(line)


def write_key(path: Path, key: bytes | None) -> None:
    """Store `key` as 64 hex digits, mode 0600 (None: delete the file).

    Raises:
        OSError: the write or the delete failed (the old file is unchanged).
    """
    if key is None:
        path.unlink(missing_ok=True)
        logger.info("signing key %s removed", path)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, (key.hex() + "\n").encode(), mode=0o600)
    logger.info("signing key stored in %s", path)


def read_timestamp(store: DataStore) -> int:
    """The saved signing timestamp (0 when there is none or it is damaged: moved aside)."""
    path = store.directory / TIMESTAMP_FILE
    try:
        doc = json.loads(path.read_bytes())
    except FileNotFoundError:
        return 0
    except (OSError, ValueError) as err:
        store.move_aside(path, str(err), "signing clock from the wall clock")
        return 0
    value = doc.get("timestamp") if isinstance(doc, dict) else None
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        store.move_aside(path, f"timestamp {value!r}", "signing clock from the wall clock")
        return 0
    return value


def write_timestamp(store: DataStore, timestamp: int) -> None:
    """Save the signing timestamp atomically. Blocking (fsync): call it off the loop.

    Raises:
        OSError: the write failed (the old file is unchanged).
    """
    store.directory.mkdir(parents=True, exist_ok=True)
    atomic_write(store.directory / TIMESTAMP_FILE,
                 (json.dumps({"timestamp": timestamp}) + "\n").encode())
