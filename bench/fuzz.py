"""Coverage-guided fuzzing (atheris, libFuzzer) of the sans-IO parsers and services.

Targets (one per run, `--target`):

- `gcs`: the ground-station endpoint over a fake vehicle. Each input is a sequence of MAVLink 2
  frames of the message ids the endpoint handles, with fuzzed payloads (and so any field
  value) and a correct checksum, so that the fuzzer reaches the services and not only the
  checksum; raw bytes are spliced in between, and time moves on. After each input: no service
  raised (`fault_reports` empty), and a PARAM_REQUEST_READ is still answered.
- `gcs-signed`: the same with a signing key set: everything unsigned must be refused, nothing
  may reach a service.
- `mcu`: the MCU link (`McuLink.receive_data`) with raw bytes, and the MCU emulator's side.
- `files`: the parameter and mission file decoders, the .plan / .waypoints / .param readers;
  only their own errors may come out.

An invariant broken is an exception, which libFuzzer reports with the input that caused it.
At the end libFuzzer prints its figures: `#N DONE cov: C ft: F` (inputs tried, coverage
counters and features reached), which docs/reliability.md quotes.

Usage:
    python bench/fuzz.py --target gcs -- -max_total_time=300
    make fuzz                      # every target, FUZZ_SECONDS each (default 120)
"""

from __future__ import annotations

import argparse
import struct
import sys
from collections.abc import Callable
from pathlib import Path

import atheris

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

# The generated MCU dialect (17 000 lines of message classes) is imported first, so it is not
# instrumented: that takes minutes and its code is pymavlink's, not ours.
import autopilot.protocol.dialect.reefglider_mcu  # noqa: F401

with atheris.instrument_imports(include=["autopilot", "gcs_scripts"]):
    from pymavlink.dialects.v20 import ardupilotmega as apm

    from autopilot.protocol import gcs_endpoint
    from autopilot.protocol.gcs.signing import key_from_passphrase
    from autopilot.protocol.gcs_endpoint import GcsEndpoint
    from autopilot.protocol.mcu_link import McuLink
    from autopilot.runtime.storage import StoredFileError, decode_mission, decode_params
    from gcs_scripts.mission_files import MissionFileError, read_plan, read_wpl
    from gcs_scripts.param_cmd import ParamFileError, read_param_file
    from sitl.mcu_emulator import McuEmulator
    from tests.protocol.fakes import IDENTITY, FakeVehicle

HANDLED = sorted(gcs_endpoint._HANDLERS)
KEY = key_from_passphrase("fuzz")


def _frame(msg_id: int, payload: bytes, seq: int, system: int, component: int) -> bytes:
    """A MAVLink 2 frame with a correct checksum (unsigned)."""
    header = struct.pack("<BBBBBBB", len(payload), 0, 0, seq, system, component,
                         msg_id & 0xFF) + struct.pack("<H", msg_id >> 8)
    crc = apm.x25crc(header + payload)
    crc.accumulate(bytes([apm.mavlink_map[msg_id].crc_extra]))
    return b"\xfd" + header + payload + struct.pack("<H", crc.crc)


def _endpoint(signed: bool) -> GcsEndpoint:
    endpoint = GcsEndpoint(FakeVehicle(), IDENTITY, now=0.0,
                           signing_key=KEY if signed else None, signing_timestamp=10**12)
    endpoint.add_channel("fuzz", datagram=True)
    return endpoint


def _answers_a_read(endpoint: GcsEndpoint, now: float) -> bool:
    request = apm.MAVLink_param_request_read_message(1, 1, b"MAX_DEPTH", -1)
    mav = apm.MAVLink(None, srcSystem=255, srcComponent=190)
    endpoint.data_to_send()
    endpoint.receive_data("fuzz", bytes(request.pack(mav)), now)
    return any(b"MAX_DEPTH" in frame for _, frame in endpoint.data_to_send())


def fuzz_gcs(data: bytes, signed: bool = False) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    endpoint = _endpoint(signed)
    now = 0.0
    seq = 0
    while fdp.remaining_bytes() > 0:
        if fdp.ConsumeIntInRange(0, 7) == 0:
            endpoint.receive_data("fuzz", fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, 64)), now)
        else:
            msg_id = HANDLED[fdp.ConsumeIntInRange(0, len(HANDLED) - 1)]
            payload = fdp.ConsumeBytes(fdp.ConsumeIntInRange(1, 255))
            system = fdp.ConsumeIntInRange(2, 255)
            endpoint.receive_data("fuzz", _frame(msg_id, payload, seq, system, 190), now)
            seq = (seq + 1) % 256
        now += fdp.ConsumeIntInRange(0, 2000) / 1000.0
        endpoint.poll(now)
    endpoint.poll(now + 10.0)
    reports = endpoint.fault_reports()
    if reports:
        raise AssertionError(f"a service raised: {reports[0].where}: {reports[0].error}")
    if signed:
        if endpoint.channel_stats("fuzz").messages_in:
            raise AssertionError("an unsigned frame was accepted with a key set")
    elif not _answers_a_read(endpoint, now + 11.0):
        raise AssertionError("PARAM_REQUEST_READ no longer answered")


def fuzz_mcu(data: bytes) -> None:
    link = McuLink(timeout_s=0.3, system_id=1)
    link.receive_data(data, 0.0)
    link.events_received()
    emulator = McuEmulator()
    emulator.receive_data(data, 0.0)


def fuzz_files(data: bytes) -> None:
    text = data.decode("utf-8", errors="replace")
    for decode in (decode_params, decode_mission):
        try:
            decode(data)
        except StoredFileError:
            pass
    readers: tuple[tuple[Callable[[str], object], type[Exception]], ...] = (
        (read_plan, MissionFileError), (read_wpl, MissionFileError),
        (read_param_file, ParamFileError))
    for read, error in readers:
        try:
            read(text)
        except error:
            pass


TARGETS: dict[str, Callable[[bytes], None]] = {
    "gcs": fuzz_gcs,
    "gcs-signed": lambda data: fuzz_gcs(data, signed=True),
    "mcu": fuzz_mcu,
    "files": fuzz_files,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--target", choices=sorted(TARGETS), required=True)
    args, libfuzzer_args = parser.parse_known_args()
    atheris.Setup([sys.argv[0], *libfuzzer_args], TARGETS[args.target])
    atheris.Fuzz()


if __name__ == "__main__":
    main()
