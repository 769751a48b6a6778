"""Storage under faults: the daemon's writer SIGKILLed at 100 random points, a full disk and a
read-only data directory. The files always load with the old or the new contents, the values in
memory stay in use, the operator is told once, and nothing saved before is lost."""

from __future__ import annotations

import asyncio
import errno
import os
import random
import select
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import MissionItem, Severity, StatusText
from autopilot.runtime import storage
from autopilot.runtime.storage import DataStore, Persister, decode_mission, decode_params

KILLS = 100


class _Mission:
    def __init__(self) -> None:
        self.items: tuple[MissionItem, ...] = ()
        self.version = 0

    def mission_version(self) -> int:
        return self.version

    def mission_items(self) -> tuple[MissionItem, ...]:
        return self.items


def _mission(k: int) -> tuple[MissionItem, ...]:
    """Version k of a mission: 1 + k % 7 items, each carrying k."""
    return tuple(
        MissionItem(seq=seq, frame=2, command=93, current=int(seq == 0), autocontinue=1,
                    param1=float(k), param2=0.0, param3=0.0, param4=0.0, x=0, y=0, z=-1.0)
        for seq in range(1 + k % 7))


def _set_version(params: ParamStore, mission: _Mission, k: int) -> None:
    params.set("DEPTH_P", float(k % 1000))
    params.set("DEPTH_I", float(k % 1000) / 10.0)
    mission.items, mission.version = _mission(k), k


def _writer(data_dir: Path, report: int, k: int) -> None:
    """The child: the daemon's Persister writing new versions after `k` back to back, each
    version's number sent on `report` once both files hold it."""
    params = ParamStore(default_param_specs())
    mission = _Mission()
    persister = Persister(DataStore(data_dir), params, mission)

    async def loop() -> None:
        nonlocal k
        while True:
            k += 1
            _set_version(params, mission, k)
            await persister.flush()
            os.write(report, f"{k}\n".encode())

    asyncio.run(loop())


def _last_reported(read_fd: int) -> int:
    text = b""
    while select.select([read_fd], [], [], 0)[0]:
        chunk = os.read(read_fd, 65536)
        if not chunk:
            break
        text += chunk
    numbers = [int(line) for line in text.split()]
    return numbers[-1] if numbers else 0


def test_sigkill_at_100_random_points_always_leaves_old_or_new(tmp_path: Path) -> None:
    rng = random.Random(14)
    mid_write = 0
    outcomes = {"old": 0, "new": 0}
    on_disk = 0  # the version both files hold (0: none written yet)
    for kill in range(KILLS):
        read_fd, write_fd = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child never returns into pytest
            try:
                os.close(read_fd)
                _writer(tmp_path, write_fd, on_disk)
            finally:
                os._exit(0)
        os.close(write_fd)
        select.select([], [], [], rng.uniform(0.0, 0.08))  # a random point of the write loop
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        old = max(on_disk, _last_reported(read_fd))
        os.close(read_fd)
        mid_write += any(p.name.endswith(".tmp") for p in tmp_path.iterdir())
        params = ParamStore(default_param_specs())
        store = DataStore(tmp_path)
        assert store.load_params(params) == [], f"kill {kill}: params did not load cleanly"
        items, messages = store.load_mission()
        assert messages == [], f"kill {kill}: mission did not load cleanly"
        if not items:
            assert old == 0, "a mission once written is never lost"
            continue
        k_mission = int(items[0].param1)
        assert items == _mission(k_mission), "the whole mission from one write"
        assert k_mission in (old, old + 1), "the mission: the old file or the new one"
        k_params = int(params.value("DEPTH_P"))
        assert params.value("DEPTH_I") == k_params / 10.0, "both values from one write"
        assert k_params in (old % 1000, (old + 1) % 1000), "params: the old file or the new"
        outcomes["new" if k_mission == old + 1 else "old"] += 1
        on_disk = k_mission
    print(f"\nstorage: {KILLS} SIGKILLs at random points; {mid_write} left a half-written "
          f"temp file; loads: {outcomes['old']} old, {outcomes['new']} new, 0 mixed or damaged")
    assert mid_write > 0, "some kills must land inside a write"
    assert not list(tmp_path.glob("*.damaged-*"))


def _failing(monkeypatch: pytest.MonkeyPatch, error: int, where: str) -> Iterator[None]:
    """Make the store's temp files fail with `error`: at `os.open` (a read-only directory) or
    at `os.write` (a full disk). Other files and descriptors are untouched. Advance the
    generator once to break the disk, once more to mend it."""
    real_open, real_write = os.open, os.write
    temp_fds: set[int] = set()

    def open_(path: str | Path, flags: int, mode: int = 0o777, **kwargs: object) -> int:
        temp = str(path).endswith(".tmp")
        if temp and where == "open":
            raise OSError(error, os.strerror(error))
        fd = real_open(path, flags, mode)
        if temp:
            temp_fds.add(fd)
        return fd

    def write(fd: int, data: bytes) -> int:
        if fd in temp_fds:
            temp_fds.discard(fd)
            raise OSError(error, os.strerror(error))
        return real_write(fd, data)

    monkeypatch.setattr(storage.os, "open", open_)
    monkeypatch.setattr(storage.os, "write", write)
    yield
    monkeypatch.setattr(storage.os, "open", real_open)
    monkeypatch.setattr(storage.os, "write", real_write)


@pytest.mark.parametrize(("error", "where"), [(errno.ENOSPC, "write"), (errno.EROFS, "open")])
def test_a_full_disk_or_read_only_dir_is_said_once_kept_in_memory_and_saved_later(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: int, where: str) -> None:
    params = ParamStore(default_param_specs())
    mission = _Mission()
    messages: list[StatusText] = []
    persister = Persister(DataStore(tmp_path), params, mission, notify=messages.append)
    _set_version(params, mission, 1)
    asyncio.run(persister.flush())
    saved = (tmp_path / "params.json").read_bytes(), (tmp_path / "mission.json").read_bytes()

    broken = _failing(monkeypatch, error, where)
    next(broken)
    _set_version(params, mission, 2)
    attempts_before = persister.failed_writes

    async def periods(count: int) -> None:
        for _ in range(count):
            await persister.flush()

    asyncio.run(periods(40))
    cause = os.strerror(error)
    assert [m.text for m in messages] == [
        f"Cannot save params.json: {cause}", f"Cannot save mission.json: {cause}"]
    assert all(m.severity is Severity.ERROR for m in messages)
    tries = persister.failed_writes - attempts_before
    assert tries <= 2 * 6, f"backoff: {tries} attempts in 40 periods, not 80"
    assert ((tmp_path / "params.json").read_bytes(),
            (tmp_path / "mission.json").read_bytes()) == saved, "what was saved stays"
    assert params.value("DEPTH_P") == 2.0 and mission.items == _mission(2), "still in use"
    assert not list(tmp_path.glob(".*.tmp"))

    next(broken, None)  # the disk has room again / the directory is writable again
    asyncio.run(periods(70))
    assert [m.text for m in messages[2:]] == ["params.json saved again",
                                              "mission.json saved again"]
    assert decode_params((tmp_path / "params.json").read_bytes())["DEPTH_P"] == 2.0
    assert decode_mission((tmp_path / "mission.json").read_bytes()) == _mission(2)


def test_an_explicit_write_request_is_tried_at_once_and_answers_false(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    params = ParamStore(default_param_specs())
    persister = Persister(DataStore(tmp_path), params, _Mission())
    broken = _failing(monkeypatch, errno.ENOSPC, "write")
    next(broken)
    results: list[bool] = []
    for _ in range(3):  # every request is tried, backoff or not
        persister.request_write(True, False, results.append)
        asyncio.run(persister.flush())
    assert results == [False, False, False]
    next(broken, None)
    persister.request_write(True, False, results.append)
    asyncio.run(persister.flush())
    assert results[-1] is True


def _mount(path: Path, options: str) -> bool:
    path.mkdir(exist_ok=True)
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                            capture_output=True, check=False)
    return result.returncode == 0


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A real 256 kB tmpfs (needs root and mount(8); skipped otherwise)."""
    mount_point = tmp_path / "disk"
    if os.geteuid() != 0 or not _mount(mount_point, "size=256k"):
        pytest.skip("needs root to mount a small tmpfs")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def test_a_real_full_disk_and_a_real_read_only_remount(small_disk: Path) -> None:
    params = ParamStore(default_param_specs())
    mission = _Mission()
    messages: list[StatusText] = []
    persister = Persister(DataStore(small_disk), params, mission, notify=messages.append)
    _set_version(params, mission, 1)
    asyncio.run(persister.flush())
    saved = (small_disk / "params.json").read_bytes()
    filler = small_disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:  # fill the disk to the last block
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as err:
        assert err.errno == errno.ENOSPC
    finally:
        os.close(fd)
    _set_version(params, mission, 2)
    asyncio.run(persister.flush())
    assert messages[0].text == "Cannot save params.json: No space left on device"
    assert (small_disk / "params.json").read_bytes() == saved
    filler.unlink()
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    _set_version(params, mission, 3)
    for _ in range(70):
        asyncio.run(persister.flush())
    assert (small_disk / "params.json").read_bytes() == saved
    params_after_boot = ParamStore(default_param_specs())
    assert DataStore(small_disk).load_params(params_after_boot) == []
    assert params_after_boot.value("DEPTH_P") == 1.0, "a boot from the read-only dir loads"
    subprocess.run(["mount", "-o", "remount,rw", str(small_disk)], check=True)
    for _ in range(70):
        asyncio.run(persister.flush())
    assert decode_params((small_disk / "params.json").read_bytes())["DEPTH_P"] == 3.0
    assert messages[-1].text == "mission.json saved again"


def test_a_damaged_file_in_a_read_only_dir_is_reported_and_left(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "params.json").write_bytes(b"{not json")
    (tmp_path / ".params.json.123.tmp").write_bytes(b"half")

    def read_only(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(storage.os, "replace", read_only)
    monkeypatch.setattr(Path, "unlink", read_only)
    messages = DataStore(tmp_path).load_params(ParamStore(default_param_specs()))
    assert [m.text for m in messages] == ["params.json damaged, left in place: defaults used"]
    assert (tmp_path / "params.json").read_bytes() == b"{not json"


def test_the_daemon_flies_on_with_a_full_disk_and_tells_the_ground_station(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The real daemon (in this process, a pty MCU, UDP): PARAM_SET on a full disk is applied
    and echoed, every frame is still answered, and the operator gets one STATUSTEXT."""
    import socket

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from autopilot.runtime.clock import LoopClock
    from autopilot.runtime.daemon import Outcome
    from tests.runtime.test_daemon_inprocess import _config, _daemon, _Mcu

    broken = _failing(monkeypatch, errno.ENOSPC, "write")
    next(broken)

    async def scenario() -> tuple[list[str], list[float]]:
        loop = asyncio.get_running_loop()
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.bind(("127.0.0.1", 0))
        gcs.setblocking(False)
        mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        mav.robust_parsing = True
        config = _config(tmp_path, f"udpout:127.0.0.1:{gcs.getsockname()[1]}")
        daemon = _daemon(config, LoopClock(loop))
        mcu = _Mcu(tmp_path / "ttyMCU")
        texts: list[str] = []
        echoed: list[float] = []

        def receive() -> None:
            while True:
                try:
                    data = gcs.recv(65536)
                except BlockingIOError:
                    return
                for message in mav.parse_buffer(data) or []:
                    if message.get_type() == "STATUSTEXT":
                        texts.append(message.text)
                    elif message.get_type() == "PARAM_VALUE" and message.param_id == "DEPTH_P":
                        echoed.append(message.param_value)

        async with asyncio.TaskGroup() as group:
            run = group.create_task(daemon.run())
            while not daemon.serial.connected:
                await asyncio.sleep(0.01)
            address = daemon.transports[0].local_address
            set_p = mavlink.MAVLink_param_set_message(1, 1, b"DEPTH_P", 7.5,
                                                      mavlink.MAV_PARAM_TYPE_REAL32)
            for tick in range(150):
                await mcu.tick()
                if tick == 10:
                    gcs.sendto(bytes(set_p.pack(mav)), address)
                receive()
            while not any("Cannot save" in t for t in texts):
                await mcu.tick()
                receive()
            daemon.request_stop()
        assert run.result() is Outcome.STOP
        assert mcu.answered == list(range(mcu.tick_number)), "every frame answered"
        gcs.close()
        mcu.peer.close()
        return texts, echoed

    texts, echoed = asyncio.run(asyncio.wait_for(scenario(), 30.0))
    assert echoed and echoed[-1] == 7.5
    assert [t for t in texts if "save" in t] == ["Cannot save params.json: No space left on device"]
    assert not (tmp_path / "data" / "params.json").exists()
