"""MAVLink 2 signing at the endpoint, against pymavlink ground stations that sign.

The signatures are pymavlink's on both sides (the fake ground stations' `MAVLink.signing`);
what is tested is the vehicle's policy: who may set or remove the key, what is refused once a
key is set, that refusals are never answered and are reported once per partner, that replays
(on the same or another channel) and forged timestamps are refused, and the clock's saving.
"""

from __future__ import annotations

import hashlib
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from autopilot.errors import LocalLinkError
from autopilot.protocol.gcs import signing
from autopilot.protocol.gcs.signing import (
    SignatureRefused,
    SigningKeyChanged,
    SigningTimestampDue,
    boot_timestamp,
    key_from_passphrase,
)
from autopilot.protocol.gcs_endpoint import GcsEndpoint
from tests.protocol.fakes import IDENTITY, MODEL, FakeGcs, FakeVehicle, Harness

KEY = key_from_passphrase("reef-glider-2026")
OTHER_KEY = key_from_passphrase("someone else")
T0 = boot_timestamp(0, 1_797_000_000.0)


def _sign(gcs: FakeGcs, key: bytes, link_id: int = 0, timestamp: int = T0) -> None:
    s = gcs.mav.signing
    s.secret_key, s.link_id, s.sign_outgoing, s.timestamp = key, link_id, True, timestamp


def _arm(gcs: FakeGcs) -> object:
    return gcs.mav.command_long_encode(1, 1, apm.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                       1, 0, 0, 0, 0, 0, 0)


def _setup(gcs: FakeGcs, key: bytes, timestamp: int = T0) -> object:
    return gcs.mav.setup_signing_encode(1, 1, list(key), timestamp)


def _signed_harness(*extra: FakeGcs) -> tuple[Harness, FakeGcs]:
    owner = FakeGcs("usb", system_id=255, component_id=190)
    h = Harness(owner, *extra)
    h.endpoint = GcsEndpoint(h.vehicle, IDENTITY, now=0.0, signing_key=KEY, signing_timestamp=T0,
                             model=MODEL)
    for g in (owner, *extra):
        h.endpoint.add_channel(g.channel)
    _sign(owner, KEY)
    return h, owner


def test_passphrase_key_is_mavproxys_sha256() -> None:
    assert KEY == hashlib.sha256(b"reef-glider-2026").digest() and len(KEY) == 32


def test_setup_signing_sets_the_key_then_unsigned_commands_are_refused_unanswered() -> None:
    gcs, stranger = FakeGcs("usb"), FakeGcs("wifi", system_id=250, component_id=1)
    h = Harness(gcs, stranger)
    h.send(gcs, _setup(gcs, KEY))
    assert gcs.received("STATUSTEXT")[-1].text == "signing: key set, unsigned packets refused"
    assert h.endpoint.events() == [SigningKeyChanged(KEY)]
    _sign(gcs, KEY)
    h.send(gcs, gcs.mav.heartbeat_encode(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    stranger.clear()
    h.send(stranger, _arm(stranger))
    h.send(stranger, stranger.mav.param_set_encode(1, 1, b"MAX_DEPTH", 5.0,
                                                   apm.MAV_PARAM_TYPE_REAL32))
    assert [m.get_type() for m in stranger.inbox] == []  # never answered
    assert h.vehicle.calls == [] and h.vehicle.params.value("MAX_DEPTH") == 10.0
    assert h.endpoint.channel_stats("wifi").signature_refused == 2
    report = [m.text for m in gcs.received("STATUSTEXT")][-1]
    assert report == "signing: packets from 250/1 refused"
    h.send(gcs, _arm(gcs))  # the owner signs: accepted
    assert gcs.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
    ack = gcs.received("COMMAND_ACK")[-1]
    assert bytes(ack.get_msgbuf())[2] & apm.MAVLINK_IFLAG_SIGNED  # our replies are signed
    assert ack._signed  # and pymavlink, holding the key, verified the signature


def test_badly_signed_and_wrong_key_frames_are_refused_radio_status_passes() -> None:
    stranger = FakeGcs("wifi", system_id=250, component_id=1)
    h, owner = _signed_harness(stranger)
    _sign(stranger, OTHER_KEY)
    h.send(stranger, _arm(stranger))
    frame = bytearray(owner.pack(_arm(owner)))
    frame[-1] ^= 0xFF  # flip a signature byte
    h.feed(owner, bytes(frame))
    assert h.vehicle.calls == []
    assert h.endpoint.channel_stats("wifi").signature_refused == 1
    assert h.endpoint.channel_stats("usb").signature_refused == 1
    stranger.mav.signing.secret_key = None
    stranger.mav.signing.sign_outgoing = False
    h.send(stranger, stranger.mav.radio_status_encode(200, 180, 90, 5, 3, 0, 0))
    assert h.endpoint.channel_stats("wifi").messages_in == 1  # accepted unsigned
    assert h.endpoint.channel_stats("wifi").signature_refused == 1


def test_replayed_frames_are_refused_on_the_same_and_on_another_channel() -> None:
    attacker = FakeGcs("wifi-attacker", system_id=7, component_id=7)
    h, owner = _signed_harness(attacker)
    captured = owner.pack(_arm(owner))
    h.feed(owner, captured)
    assert [c[0] for c in h.vehicle.calls] == ["arm"]
    h.feed(owner, captured)  # the same bytes again
    h.feed(attacker, captured)  # from another address: a new channel
    assert [c[0] for c in h.vehicle.calls] == ["arm"]
    assert h.endpoint.channel_stats("usb").signature_refused == 1
    assert h.endpoint.channel_stats("wifi-attacker").signature_refused == 1
    assert all(m.get_type() != "COMMAND_ACK" for m in attacker.inbox)


def test_a_forged_future_timestamp_cannot_lock_the_owner_out() -> None:
    """pymavlink stores a frame's timestamp before it compares the signature; the codec puts
    the table back when the frame is refused."""
    forger = FakeGcs("wifi", system_id=255, component_id=190)  # the owner's ids and link id
    h, owner = _signed_harness(forger)
    _sign(forger, OTHER_KEY, timestamp=2**47)
    for _ in range(3):
        h.send(forger, _arm(forger))
    before = len(h.vehicle.calls)
    h.send(owner, _arm(owner))
    assert len(h.vehicle.calls) == before + 1
    assert owner.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED


def test_setup_signing_refused_while_armed_and_answered() -> None:
    h, owner = _signed_harness()
    h.send(owner, _arm(owner))
    h.send(owner, _setup(owner, OTHER_KEY))
    assert owner.received("STATUSTEXT")[-1].text == "signing: key not changed while armed"
    assert [e for e in h.endpoint.events() if isinstance(e, SigningKeyChanged)] == []
    h.send(owner, _arm(owner))  # still the old key
    assert owner.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED


def test_remove_needs_a_signed_link_and_then_unsigned_is_accepted() -> None:
    stranger = FakeGcs("wifi", system_id=250, component_id=1)
    h, owner = _signed_harness(stranger)
    h.send(stranger, _setup(stranger, bytes(32), 0))  # unsigned remove: refused, unanswered
    assert stranger.received("STATUSTEXT") == []
    h.send(owner, _setup(owner, bytes(32), 0))
    assert owner.received("STATUSTEXT")[-1].text == "signing: off, unsigned packets accepted"
    assert SigningKeyChanged(None) in h.endpoint.events()
    h.send(stranger, _arm(stranger))
    assert stranger.received("COMMAND_ACK")[-1].result == apm.MAV_RESULT_ACCEPTED
    assert bytes(stranger.received("COMMAND_ACK")[-1].get_msgbuf())[2] == 0  # not signed


def test_refusals_reported_once_per_partner_bounded_and_expiring() -> None:
    stranger = FakeGcs("wifi", system_id=1, component_id=1)
    h, owner = _signed_harness(stranger)
    h.send(owner, owner.mav.heartbeat_encode(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0))
    for i in range(1000):  # a thousand ground stations' worth of ids
        stranger.mav.srcSystem, stranger.mav.srcComponent = 1 + i % 250, 1 + i // 250
        h.send(stranger, _arm(stranger))
        h.send(stranger, _arm(stranger))
    assert h.endpoint.channel_stats("wifi").signature_refused == 2000
    assert h.vehicle.calls == []
    assert all(m.get_type() not in ("COMMAND_ACK", "STATUSTEXT") for m in stranger.inbox)
    h.run_until(signing.REPORT_INTERVAL_S + 1.0)
    texts = [m.text for m in owner.received("STATUSTEXT") if "packets from" in m.text]
    assert texts == ["signing: packets from 1/1 refused",
                     "signing: packets from 250/4 +998 others refused"]  # not 1000 lines
    refused = [e for e in h.endpoint.events() if isinstance(e, SignatureRefused)]
    assert sum(1 + e.others for e in refused) == 1000  # every partner once, for the log
    service = h.endpoint._signing  # the partner table itself
    assert len(service.refused_partners()) == signing.MAX_REFUSED_PARTNERS
    assert service.streams == 1  # the owner's; no entry from any refused frame
    h.endpoint.poll(signing.REFUSAL_MEMORY_S + 1.0)
    assert service.refused_partners() == {}


def test_timestamp_saved_at_boot_then_every_thirty_seconds() -> None:
    h, owner = _signed_harness()
    h.run_until(95.0)
    due = [e.timestamp for e in h.endpoint.events() if isinstance(e, SigningTimestampDue)]
    assert len(due) == 4  # t = 0, 30, 60, 90
    assert due[0] >= T0
    steps = [b - a for a, b in zip(due, due[1:], strict=False)]
    assert all(29.9 * signing.TICKS_PER_S <= s <= 30.1 * signing.TICKS_PER_S for s in steps)


def test_boot_timestamp_resumes_ahead_of_the_saved_one_or_at_the_wall_clock() -> None:
    saved = 300_000_000_000
    assert boot_timestamp(saved, 0.0) == saved + int(signing.BOOT_ADVANCE_S * 1e5)
    wall = time.time()
    assert boot_timestamp(saved, wall) == int((wall - signing.EPOCH_UNIX_S) * 1e5)
    assert signing.BOOT_ADVANCE_S > signing.SAVE_EVERY_S + signing.NEW_STREAM_WINDOW_S


def test_frames_signed_before_a_restart_are_refused_after_it() -> None:
    """The saved timestamp is at most SAVE_EVERY_S behind; the next boot starts BOOT_ADVANCE_S
    past it, so a stream pymavlink sees first is already too old."""
    h, owner = _signed_harness()
    h.run_until(29.0)  # saved at t = 0, then 29 s of signed traffic
    saved = [e.timestamp for e in h.endpoint.events() if isinstance(e, SigningTimestampDue)][-1]
    owner.mav.signing.timestamp = h.endpoint.signing_timestamp(h.now)
    captured = owner.pack(_arm(owner))
    reboot = GcsEndpoint(FakeVehicle(), IDENTITY, now=0.0, signing_key=KEY,
                         signing_timestamp=boot_timestamp(saved, 0.0), model=MODEL)
    reboot.add_channel("usb")
    reboot.receive_data("usb", captured, 0.0)
    assert reboot.channel_stats("usb").signature_refused == 1
    assert reboot.channel_stats("usb").messages_in == 0


@pytest.mark.parametrize("key", [b"short", bytes(33)])
def test_a_boot_key_of_the_wrong_length_is_a_local_error(key: bytes) -> None:
    with pytest.raises(LocalLinkError):
        GcsEndpoint(FakeVehicle(), IDENTITY, now=0.0, signing_key=key, model=MODEL)
