"""Write firmware/tests/vectors.txt: MCU-link byte strings that both ends' test suites check.

The Python link (pymavlink's dialect module, McuLink, McuEmulator) is the reference: this script
encodes frames with it and feeds each input stream to an McuEmulator to get the counters. The
firmware's C++ tests (firmware/tests/test_vectors.cpp) decode and encode the same bytes and must
reach the same fields and counters; tests/protocol/test_link_vectors.py checks that the file is
what this script writes and that the Python link still agrees with it.

Lines (one vector each; floats are float32 values written exactly):
    sensors NAME HEX seq=N field=value ...    a REEFGLIDER_MCU_SENSORS frame the MCU sends
    heartbeat NAME HEX seq=N status=N          the MCU's HEARTBEAT
    command NAME HEX field=value ...          a REEFGLIDER_MCU_COMMAND frame the daemon sends
    stream NAME HEX counter=N ...             bytes fed to an MCU that has sent ticks 0..9

Usage:
    python scripts/gen_link_vectors.py            # rewrite the file
    python scripts/gen_link_vectors.py --check    # exit 1 if the committed file differs
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.link_contract import (  # noqa: E402
    CommandFlags,
    ImuCalibration,
    McuStatus,
    PistonCommand,
    SensorFrame,
)
from autopilot.protocol.dialect import reefglider_mcu as dialect  # noqa: E402
from autopilot.protocol.mcu_link import (  # noqa: E402
    McuLink,
    sensor_frame_to_message,
)
from sitl.mcu_emulator import McuEmulator  # noqa: E402

VECTORS = ROOT / "firmware" / "tests" / "vectors.txt"
TICKS_SENT = 10
HEARTBEAT_BYTES = 21  # header 10 + payload 9 + checksum 2
COUNTERS = ("frames_received", "crc_errors", "garbage_bytes", "sequence_gaps", "frames_lost",
            "other_messages", "frames_rejected")


def _frame(tick: int, status: McuStatus = McuStatus.NONE, pistons: Sequence[float] =
           (50.0, 25.5, math.nan, 75.25)) -> SensorFrame:
    return SensorFrame(
        tick=tick, mcu_time_us=tick * 20_000 + 7, quat_wxyz=(0.5, -0.5, 0.5, -0.5),
        rate_body_rad_s=(0.0009765625, -0.25, 1.5), imu_calib=ImuCalibration(3, 3, 2, 0),
        pressure_pa=101325.0, temperature_c=19.8125,
        piston_mm=(pistons[0], pistons[1], pistons[2], pistons[3]), battery_v=12.0625,
        leak=False, status=status)


def _packer(system_id: int, component_id: int, seq: int) -> dialect.MAVLink:
    mav = dialect.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.seq = seq
    return mav


def _command(tick: int, targets: Sequence[float] = (40.0, 45.0, 55.0, 60.0), flags: int = 1,
             *, seq: int = 0, source: tuple[int, int] = (1, 1),
             target: tuple[int, int] = (1, 158)) -> bytes:
    message = dialect.MAVLink_reefglider_mcu_command_message(
        target_system=target[0], target_component=target[1], tick=tick, target=list(targets),
        flags=flags)
    return bytes(message.pack(_packer(source[0], source[1], seq)))


def _with_crc_extra(frame: bytes, crc_extra: int) -> bytes:
    """The frame re-checksummed with another CRC_EXTRA: a peer built from another layout."""
    crc = dialect.x25crc(frame[1:-2])
    crc.accumulate(bytes([crc_extra]))
    return frame[:-2] + struct.pack("<H", crc.crc)


def _heartbeat_v1() -> bytes:
    mav = _packer(1, 1, 0)
    mav.WIRE_PROTOCOL_VERSION = "1.0"
    message = dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    return bytes(message.pack(mav, force_mavlink1=True))


def _unknown_id_frame() -> bytes:
    """A well-formed MAVLink 2 frame with message id 59050, which the dialect lacks."""
    payload = bytes(range(1, 9))
    header = struct.pack("<BBBBBBBH", 0xFD, len(payload), 0, 0, 3, 1, 1, 59050 & 0xFFFF)
    header += bytes([59050 >> 16])
    crc = dialect.x25crc(header[1:] + payload)
    crc.accumulate(bytes([0]))
    return header + payload + struct.pack("<H", crc.crc)


def _signed(frame: bytes) -> bytes:
    """The frame with the signed incompat flag and a 13-byte signature (not checked)."""
    unsigned = bytes([frame[0], frame[1], 0x01]) + frame[3:-2]
    return _with_crc_extra(unsigned + b"\0\0", dialect.MAVLink_reefglider_mcu_command_message
                           .crc_extra) + bytes(range(13))


def _streams() -> Iterator[tuple[str, bytes]]:
    good = _command(9)
    yield "good_command", good
    yield "garbage_then_command", bytes(range(1, 38)) + _command(9)
    corrupt = bytearray(_command(9, seq=0))
    corrupt[14] ^= 0x40
    yield "bad_crc_then_good", bytes(corrupt) + _command(9, seq=1)
    yield "wrong_crc_extra", _with_crc_extra(_command(9), 181)
    yield "truncated_then_good", _command(8)[:20] + _command(9, seq=1)
    yield "mavlink1_heartbeat", _heartbeat_v1()
    bad_v1 = bytearray(_heartbeat_v1())
    bad_v1[-1] ^= 0xFF
    yield "mavlink1_bad_crc", bytes(bad_v1)
    yield "unknown_message_id", _unknown_id_frame()
    heartbeat = dialect.MAVLink_heartbeat_message(12, 8, 0, 0, 4, 3)
    yield "daemon_heartbeat", bytes(heartbeat.pack(_packer(1, 1, 0)))
    yield "from_another_component", _command(9, source=(1, 190))
    yield "from_another_system", _command(9, source=(2, 1))
    yield "to_another_component", _command(9, target=(1, 1))
    yield "broadcast", _command(9, target=(0, 0))
    yield "tick_not_yet_sent", _command(10)
    yield "older_then_newer", _command(9, seq=0) + _command(5, seq=1) + _command(9, seq=2)
    yield "target_above_stroke", _command(9, (40.0, 100.5, 55.0, 60.0))
    yield "target_negative", _command(9, (40.0, 45.0, -0.25, 60.0))
    yield "target_nan", _command(9, (40.0, math.nan, 55.0, 60.0))
    yield "target_inf", _command(9, (math.inf, 45.0, 55.0, 60.0))
    yield "unknown_flag", _command(9, flags=5)
    yield "hold_flag", _command(9, flags=3)
    yield "lost_ticks_and_sequence_gap", _command(3, seq=4) + _command(9, seq=7)
    yield "signed_frame", _signed(_command(9))
    bad_flags = bytearray(_command(9))
    bad_flags[2] = 0x02
    yield "unknown_incompat_flag", _with_crc_extra(bytes(bad_flags), 180)
    long_length = bytearray(_command(7, seq=0))
    long_length[1] = 0xF0
    yield "corrupted_length_then_good", (bytes(long_length) + _command(8, seq=1)
                                         + _command(9, seq=2) + bytes(300))
    yield "flood_same_tick", b"".join(_command(9, seq=s) for s in range(40))


def _fmt(value: float) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    as32 = struct.unpack("<f", struct.pack("<f", value))[0]
    if as32 != value:
        raise ValueError(f"{value} is not a float32")
    return repr(value)


def _floats(values: Sequence[float]) -> str:
    return ",".join(_fmt(v) for v in values)


def _sensor_line(name: str, frame: SensorFrame, seq: int) -> str:
    message = sensor_frame_to_message(frame)
    data = bytes(message.pack(_packer(1, 158, seq)))
    c = frame.imu_calib
    fields = [f"seq={seq}", f"tick={frame.tick}", f"time_boot_us={frame.mcu_time_us}",
              f"q={_floats(frame.quat_wxyz)}", f"rates={_floats(frame.rate_body_rad_s)}",
              f"calib={c.system},{c.gyro},{c.accel},{c.mag}",
              f"pressure={_fmt(frame.pressure_pa)}", f"temperature={_fmt(frame.temperature_c)}",
              f"piston={_floats(frame.piston_mm)}", f"battery={_fmt(frame.battery_v)}",
              f"leak={int(frame.leak)}", f"status={int(frame.status)}"]
    return " ".join(["sensors", name, data.hex(), *fields])


def _lines() -> Iterator[str]:
    yield "# Generated by scripts/gen_link_vectors.py from the Python link; do not edit."
    yield _sensor_line("tick_1", _frame(1), 0)
    yield _sensor_line("surfacing_stall", _frame(4_000_000_000, McuStatus(9)), 255)
    yield _sensor_line("all_zero_tail", _frame(0, pistons=(0.0, 0.0, 0.0, 0.0)), 3)
    surfacing = McuEmulator()  # boot: the watchdog is active, the state CRITICAL
    surfacing.send_sensor_frame(_frame(0, McuStatus.IMU_FAULT))
    heartbeat = surfacing.data_to_send()[:HEARTBEAT_BYTES]  # tick 0: the HEARTBEAT first
    yield f"heartbeat surfacing {heartbeat.hex()} seq=0 status=3"
    active = McuEmulator()  # a command in force, no fault: ACTIVE
    active.send_sensor_frame(_frame(0))
    active.data_to_send()
    active.receive_data(_command(0), 0.01)
    active.effective_targets(0.02)
    active.send_sensor_frame(_frame(50))
    heartbeat = active.data_to_send()[:HEARTBEAT_BYTES]
    yield f"heartbeat active {heartbeat.hex()} seq=2 status=0"
    link = McuLink()
    for name, command in (("armed", PistonCommand(7, (40.0, 45.0, 55.0, 60.0),
                                                  CommandFlags.ARMED)),
                          ("hold", PistonCommand(8, (0.0, 100.0, 0.5, 99.5), CommandFlags.HOLD)),
                          ("zeros", PistonCommand(0, (0.0, 0.0, 0.0, 0.0), CommandFlags.NONE))):
        link.send_command(command)
        data = link.data_to_send()
        yield " ".join(["command", name, data.hex(), f"seq={data[4]}", "target_system=1",
                        "target_component=158", f"tick={command.tick}",
                        f"target={_floats(command.target_mm)}", f"flags={int(command.flags)}"])
    for name, data in _streams():
        emulator = McuEmulator()
        for tick in range(TICKS_SENT):
            emulator.send_sensor_frame(_frame(tick))
        emulator.data_to_send()
        emulator.receive_data(data, 0.2)
        stats = emulator.stats
        counts = [f"{counter}={getattr(stats, counter)}" for counter in COUNTERS]
        yield " ".join(["stream", name, data.hex(), *counts])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only, write nothing")
    args = parser.parse_args(argv)
    text = "\n".join(_lines()) + "\n"
    if args.check:
        if not VECTORS.exists() or VECTORS.read_text(encoding="utf-8") != text:
            print(f"{VECTORS.relative_to(ROOT)} is stale: run scripts/gen_link_vectors.py")
            return 1
        print(f"{VECTORS.relative_to(ROOT)} is up to date")
        return 0
    VECTORS.write_text(text, encoding="utf-8")
    print(f"wrote {VECTORS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
