"""MAVLink 2 signing against the real daemon (SITL on a pty, real UDP): MAVProxy's `signing`
module, a signed pymavlink client, an unsigned one, and captured frames replayed before and
after a restart of the daemon.

The absence of an answer is shown without waiting for it: the refused frame is followed, on the
same channel, by a signed request, and the daemon handles a channel's frames in order, so once
the request's answer is in, the refused frame's answer would have been too.
"""

from __future__ import annotations

import hashlib
import json
import stat
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import all as apm

from autopilot.runtime.signing_files import TIMESTAMP_FILE, read_key
from tests.clients.conftest import StartVehicle
from tests.clients.test_mavproxy import REPLY_TIMEOUT_S, _connect
from tests.clients.vehicle import SitlVehicle, UdpPeer, is_heartbeat

PASSPHRASE = "reefglider-signing-test"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()
VERSION = apm.MAV_CMD_REQUEST_PROTOCOL_VERSION  # harmless requests, told apart by their id
CAPABILITIES = apm.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES


def _command(peer: UdpPeer, command: int) -> Any:
    return peer.mav.command_long_encode(1, 1, command, 0, 1, 0, 0, 0, 0, 0, 0)


def _acks(peer: UdpPeer, command: int, since: int) -> list[Any]:
    return peer.received(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, since)


def _answered(vehicle: SitlVehicle, command: int, since: int) -> None:
    vehicle.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                     REPLY_TIMEOUT_S, f"COMMAND_ACK for {command}", since=since)


def test_mavproxy_signing_setup_refuses_unsigned_clients_and_remove(
        start_vehicle: StartVehicle, tmp_path: Path) -> None:
    vehicle = start_vehicle()
    mavproxy = _connect(vehicle, tmp_path / "mavproxy")
    since = mavproxy.command(f"signing setup {PASSPHRASE}")
    mavproxy.expect(r"signing: key set, unsigned packets refused", REPLY_TIMEOUT_S, since)
    key_file = vehicle.data_dir / "signing.key"
    _next_heartbeat(vehicle)  # the key is stored once its answer is out
    assert read_key(key_file) == KEY and stat.S_IMODE(key_file.stat().st_mode) == 0o600

    mavproxy.command("param watch MAX_DEPTH")  # print every PARAM_VALUE of it
    since = mavproxy.command("param set MAX_DEPTH 4.5")  # MAVProxy signs now: accepted
    mavproxy.expect(r"> MAX_DEPTH=4\.500000", REPLY_TIMEOUT_S, since)  # the vehicle's echo

    observer = vehicle.observer  # an unsigned pymavlink ground station
    mark = observer.mark()
    observer.send(observer.mav.param_set_encode(1, 1, b"MAX_DEPTH", 3.0,
                                                apm.MAV_PARAM_TYPE_REAL32))
    observer.send(_command(observer, VERSION))
    observer.sign(KEY, link_id=3)
    observer.send(_command(observer, CAPABILITIES))
    _answered(vehicle, CAPABILITIES, mark)
    assert _acks(observer, VERSION, mark) == []  # refused, unanswered
    echoes = observer.received(lambda m: m.get_type() == "PARAM_VALUE", mark)
    assert all(m.param_value == 4.5 for m in echoes)  # MAVProxy's set echoed, not the stranger's
    since = mavproxy.command("param fetch MAX_DEPTH")
    mavproxy.expect(r"MAX_DEPTH = 4\.5", REPLY_TIMEOUT_S, since)  # unchanged by the stranger
    mavproxy.expect(r"signing: packets from 255/190 refused", REPLY_TIMEOUT_S)

    observer.sign(None)  # it would refuse the vehicle's unsigned frames once signing is off
    since = mavproxy.command("signing remove")
    mavproxy.expect(r"signing: off, unsigned packets accepted", REPLY_TIMEOUT_S, since)
    _next_heartbeat(vehicle)
    assert not key_file.exists()
    mark = observer.mark()
    observer.send(_command(observer, VERSION))
    _answered(vehicle, VERSION, mark)
    mavproxy.close()


def _next_heartbeat(vehicle: SitlVehicle) -> None:
    """The daemon acts on an event after the answer has gone out: by its next heartbeat."""
    vehicle.wait_for(is_heartbeat, REPLY_TIMEOUT_S, "HEARTBEAT", since=vehicle.observer.mark())


def test_signed_client_and_replays_before_and_after_a_restart(
        start_vehicle: StartVehicle, tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    data_dir.mkdir()
    key_file = data_dir / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    key_file.chmod(0o600)

    first = start_vehicle(data_dir)
    peer = first.observer
    peer.sign(KEY)
    mark = peer.mark()
    _, beat = peer.wait_for(is_heartbeat, REPLY_TIMEOUT_S, "HEARTBEAT", since=mark)
    assert beat._signed  # signed by the vehicle, and checked by pymavlink here
    captured = peer.send(_command(peer, VERSION))
    _answered(first, VERSION, mark)
    peer.send_raw(captured)  # the same frame again
    peer.send(_command(peer, CAPABILITIES))
    _answered(first, CAPABILITIES, mark)
    assert len(_acks(peer, VERSION, mark)) == 1
    assert first.stop() == 0
    saved = json.loads((data_dir / TIMESTAMP_FILE).read_text())["timestamp"]
    assert saved > 0

    second = start_vehicle(data_dir)
    peer = second.observer
    peer.sign(KEY)
    # The vehicle's clock resumed ahead of the saved one: the peer takes it from its signed
    # heartbeat (as MAVProxy and QGroundControl do) before its own frames are new enough.
    peer.wait_for(is_heartbeat, REPLY_TIMEOUT_S, "HEARTBEAT", since=peer.mark())
    mark = peer.mark()
    peer.send_raw(captured)  # from before the restart
    peer.send(_command(peer, CAPABILITIES))
    _answered(second, CAPABILITIES, mark)
    assert _acks(peer, VERSION, mark) == []
