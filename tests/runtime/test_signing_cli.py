"""`reefglider-gcs signing setup|remove|keyfile` and `--signing-key` against the real daemon
(in this process, its udpin endpoint; the tool in a thread, as an operator runs it)."""

from __future__ import annotations

import asyncio
import stat
from pathlib import Path

import pytest

from autopilot.protocol.gcs.signing import key_from_passphrase
from autopilot.runtime.clock import LoopClock
from autopilot.runtime.config import Config, SerialSpec, parse_gcs_url
from autopilot.runtime.daemon import Daemon, Outcome, load_core
from autopilot.runtime.gcs_transport import UdpIn
from autopilot.runtime.logs import make_run_dir
from autopilot.runtime.signing_files import read_key
from autopilot.runtime.storage import DataStore
from gcs_scripts.__main__ import main as gcs_main
from tests.runtime.test_daemon_inprocess import IDENTITY, _until

PASSPHRASE = "coral bleaching survey"


def test_setup_use_and_remove_from_the_operator_tools(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    keyfile = tmp_path / "op.key"
    assert gcs_main(["signing", "keyfile", PASSPHRASE, "-o", str(keyfile)]) == 0
    assert stat.S_IMODE(keyfile.stat().st_mode) == 0o600
    config = Config(serial=SerialSpec(str(tmp_path / "ttyNONE")),
                    gcs=(parse_gcs_url("udpin:127.0.0.1:0"),),
                    data_dir=tmp_path / "data", log_dir=tmp_path / "logs")

    async def scenario() -> list[int]:
        clock = LoopClock(asyncio.get_running_loop())
        store = DataStore(config.data_dir)
        daemon = Daemon(config, clock, make_run_dir(config.log_dir, 0.0), IDENTITY,
                        load_core(config.vehicle_file, store), store)
        statuses = []
        async with asyncio.TaskGroup() as group:
            run = group.create_task(daemon.run())
            await _until(lambda: bool(daemon.transports))
            (transport,) = daemon.transports
            assert isinstance(transport, UdpIn)
            await _until(lambda: transport.listening)  # listed before it is opened
            link = ["--connect", f"udpout:127.0.0.1:{transport.local_address[1]}",
                    "--timeout", "10"]
            for argv in (["signing", "setup", PASSPHRASE, *link],
                         ["param", "get", "MAX_DEPTH", "--signing-key", str(keyfile), *link],
                         ["signing", "remove", *link],
                         ["signing", "remove", "--signing-key", str(keyfile), *link]):
                statuses.append(await asyncio.to_thread(gcs_main, argv))
            daemon.request_stop()
        assert run.result() is Outcome.STOP
        return statuses

    statuses = asyncio.run(asyncio.wait_for(scenario(), 60.0))
    out, err = capsys.readouterr()
    assert statuses == [0, 0, 1, 0]
    assert "signing: key set, unsigned packets refused" in out
    assert "MAX_DEPTH" in out
    assert "removes its key only over a signed link: give --signing-key" in err
    assert "signing: off, unsigned packets accepted" in out
    assert read_key(config.data_dir / "signing.key") is None  # removed
    assert key_from_passphrase(PASSPHRASE).hex() in keyfile.read_text()
