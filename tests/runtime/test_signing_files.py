"""The signing key file (mode 0600, owned by the user, passphrase or hex) and the timestamp
file (atomic, a damaged one moved aside)."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

import pytest

from autopilot.__main__ import parse_args
from autopilot.runtime.config import ConfigError
from autopilot.runtime.signing_files import (
    TIMESTAMP_FILE,
    read_key,
    read_timestamp,
    write_key,
    write_timestamp,
)
from autopilot.runtime.storage import DataStore


def _key_file(tmp_path: Path, text: str, mode: int = 0o600) -> Path:
    path = tmp_path / "signing.key"
    path.write_text(text)
    path.chmod(mode)
    return path


def test_a_passphrase_file_gives_mavproxys_key(tmp_path: Path) -> None:
    assert read_key(_key_file(tmp_path, "reef glider\n")) == hashlib.sha256(
        b"reef glider").digest()


def test_a_hex_file_is_the_key_itself(tmp_path: Path) -> None:
    key = bytes(range(32))
    assert read_key(_key_file(tmp_path, key.hex().upper() + "\n")) == key


def test_no_file_means_no_signing(tmp_path: Path) -> None:
    assert read_key(tmp_path / "absent.key") is None


@pytest.mark.parametrize(("mode", "message"), [
    (0o644, "has mode 0644: others may read it; chmod 600"),
    (0o640, "has mode 0640"),
    (0o602, "has mode 0602"),
])
def test_a_key_others_can_read_is_refused(tmp_path: Path, mode: int, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        read_key(_key_file(tmp_path, "secret", mode))


def test_a_key_of_another_user_is_refused(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    path = _key_file(tmp_path, "secret")
    monkeypatch.setattr(os, "getuid", lambda: os.stat(path).st_uid + 1)
    with pytest.raises(ConfigError, match="owned by uid"):
        read_key(path)


@pytest.mark.parametrize("text", ["", "\n", "   \n"])
def test_an_empty_key_file_is_refused(tmp_path: Path, text: str) -> None:
    with pytest.raises(ConfigError, match="is empty"):
        read_key(_key_file(tmp_path, text))


def test_a_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / "dir.key").mkdir()
    with pytest.raises(ConfigError, match="not a regular file"):
        read_key(tmp_path / "dir.key")


def test_write_key_is_0600_and_remove_deletes(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "signing.key"
    key = hashlib.sha256(b"x").digest()
    write_key(path, key)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert read_key(path) == key
    write_key(path, None)
    assert not path.exists()
    write_key(path, None)  # already gone: fine


def test_timestamp_round_trip_and_damage(tmp_path: Path) -> None:
    store = DataStore(tmp_path, wall_clock=lambda: 1_797_000_000.0)
    assert read_timestamp(store) == 0
    write_timestamp(store, 123_456_789_012)
    assert read_timestamp(store) == 123_456_789_012
    for damage in (b"{not json", b'{"timestamp": -5}', b'{"timestamp": "x"}', b"[]"):
        (tmp_path / TIMESTAMP_FILE).write_bytes(damage)
        assert read_timestamp(store) == 0
        assert not (tmp_path / TIMESTAMP_FILE).exists()
    assert len(list(tmp_path.glob(f"{TIMESTAMP_FILE}.damaged-*"))) == 4


def test_command_line_signing_key() -> None:
    config = parse_args(["--serial", "/dev/x", "--signing-key", "/etc/rg.key"], {})
    assert config.signing_key_path == Path("/etc/rg.key")
    default = parse_args(["--serial", "/dev/x", "--data-dir", "/d"], {})
    assert default.signing_key_file is None and default.signing_key_path == Path("/d/signing.key")
