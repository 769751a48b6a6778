"""A ground-station flood on the real daemon while it holds depth (issue 14, item 2).

SITL in real time (the plant and MCU emulator on a pty, the daemon `python -m autopilot`, its
headless ground station arming it in ALT_HOLD at 0.5 m, started at 0.5 m). After `--settle`
seconds, a baseline window of `--baseline` seconds, then `--flood` seconds of `--rate` messages
per second on both of the daemon's ground-station endpoints: a third valid (harmless requests:
PARAM_REQUEST_READ, REQUEST_MESSAGE, MISSION_REQUEST_LIST, PING, TIMESYNC, HEARTBEAT, from
random system ids), a third malformed (those frames with one byte changed), a third random
bytes. Printed per window, from the daemon's PM records (10 s windows) and the observer's
GLOBAL_POSITION_INT: ticks, late and missed ticks, p99 and max frame-to-command latency, CPU,
RSS at the start and end, the depth's mean and worst error; and the load average, since the
daemon shares the machine.

Usage:
    python bench/gcs_flood.py                      # 30 s settle, 60 s baseline, 120 s flood
    python bench/gcs_flood.py --flood 600          # the 10-minute version
    python bench/gcs_flood.py --realtime 12        # the daemon on SCHED_FIFO, as on the vehicle
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import ardupilotmega as apm

from tests.clients.vehicle import SitlVehicle

TARGET_DEPTH_M = 0.5


def _valid(mav: apm.MAVLink, rng: random.Random) -> bytes:
    mav.srcSystem = rng.randrange(2, 256)
    choice = rng.randrange(6)
    message: Any
    if choice == 0:
        message = apm.MAVLink_param_request_read_message(1, 1, b"MAX_DEPTH", -1)
    elif choice == 1:
        message = apm.MAVLink_command_long_message(1, 1, apm.MAV_CMD_REQUEST_MESSAGE, 0,
                                                   apm.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                                   0, 0, 0, 0, 0, 0)
    elif choice == 2:
        message = apm.MAVLink_mission_request_list_message(1, 1, 0)
    elif choice == 3:
        message = apm.MAVLink_ping_message(rng.randrange(2**32), rng.randrange(2**16), 0, 0)
    elif choice == 4:
        message = apm.MAVLink_timesync_message(0, rng.randrange(2**40))
    else:
        message = apm.MAVLink_heartbeat_message(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID,
                                                0, 0, 0, 3)
    frame = bytes(message.pack(mav))
    mav.seq = (mav.seq + 1) % 256
    return frame


def _packet(kind: int, mav: apm.MAVLink, rng: random.Random) -> bytes:
    if kind == 0:
        return _valid(mav, rng)
    if kind == 1:
        frame = bytearray(_valid(mav, rng))
        frame[rng.randrange(1, len(frame))] ^= rng.randrange(1, 256)
        return bytes(frame)
    return rng.randbytes(rng.randrange(1, 280))


def _daemon_address(sock: socket.socket) -> tuple[str, int]:
    sock.settimeout(10.0)
    _, address = sock.recvfrom(65536)
    return address


def _pm_records(log_dir: Path) -> list[dict[str, Any]]:
    records = []
    for path in log_dir.glob("*/pm.jsonl"):
        for line in path.read_text().splitlines():
            record = json.loads(line)
            if record.get("type") == "PM":
                records.append(record)
    return sorted(records, key=lambda r: r["time_s"])


def _window(records: list[dict[str, Any]], depths: list[tuple[float, float]],
            start: float, end: float) -> dict[str, float]:
    inside = [r for r in records if start < r["time_s"] <= end + 1.0]
    errors = [d - TARGET_DEPTH_M for t, d in depths if start <= t <= end]
    return {
        "pm_windows": len(inside),
        "ticks": sum(r["ticks"] for r in inside),
        "late": sum(r["late_ticks"] for r in inside),
        "missed": sum(r["missed_ticks"] for r in inside),
        "p99_ms": max((r["p99_latency_s"] for r in inside), default=0.0) * 1e3,
        "max_ms": max((r["max_latency_s"] for r in inside), default=0.0) * 1e3,
        "cpu_pct": statistics.fmean(r["cpu_pct"] for r in inside) if inside else 0.0,
        "rss_first_mb": inside[0]["rss_mb"] if inside else 0.0,
        "rss_last_mb": inside[-1]["rss_mb"] if inside else 0.0,
        "depth_mean_err_mm": statistics.fmean(errors) * 1e3 if errors else float("nan"),
        "depth_worst_err_mm": max((abs(e) for e in errors), default=float("nan")) * 1e3,
        "gcs_errors": inside[-1].get("gcs_errors", 0) if inside else 0,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--settle", type=float, default=30.0)
    parser.add_argument("--baseline", type=float, default=60.0)
    parser.add_argument("--flood", type=float, default=120.0)
    parser.add_argument("--rate", type=float, default=1000.0, help="messages per second")
    parser.add_argument("--realtime", metavar="PRIORITY",
                        help="the daemon on SCHED_FIFO at this priority (its --realtime)")
    args = parser.parse_args()
    rng = random.Random(14)
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp)
        client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vehicle = SitlVehicle(run / "data", run / "logs", (
            "--arm", "--mode", "ALT_HOLD", "--target-depth", str(TARGET_DEPTH_M),
            "--start-depth", str(TARGET_DEPTH_M),
            *(() if args.realtime is None else ("--realtime", args.realtime))))
        try:
            client.bind(("127.0.0.1", vehicle.client_port))
            vehicle.wait_heartbeat()
            targets = [(client, _daemon_address(client))]
            observer_address = vehicle.observer.vehicle_address
            assert observer_address is not None
            other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            targets.append((other, observer_address))
            start = time.monotonic()
            flood_start = start + args.settle + args.baseline
            flood_end = flood_start + args.flood
            while time.monotonic() < flood_start:
                time.sleep(0.5)
            mav = apm.MAVLink(None, srcSystem=200, srcComponent=190)
            sent = [0, 0, 0]
            period = 0.01
            next_batch = time.monotonic()
            while next_batch < flood_end:
                for _ in range(round(args.rate * period)):
                    kind = rng.randrange(3)
                    sock, address = targets[rng.randrange(len(targets))]
                    try:
                        sock.sendto(_packet(kind, mav, rng), address)
                        sent[kind] += 1
                    except BlockingIOError:
                        pass
                next_batch += period
                time.sleep(max(0.0, next_batch - time.monotonic()))
            time.sleep(11.0)  # the PM window that holds the flood's end
            depths = [(t, -m.relative_alt / 1000.0) for t, m in vehicle.observer.messages
                      if m.get_type() == "GLOBAL_POSITION_INT"]
        finally:
            status = vehicle.stop()
            client.close()
        records = _pm_records(run / "logs")
        base = _window(records, depths, start + args.settle, flood_start)
        flood = _window(records, depths, flood_start, flood_end)
    load = os.getloadavg()
    print(f"flood: {sum(sent)} packets in {args.flood:.0f} s "
          f"({sum(sent) / args.flood:.0f}/s; valid {sent[0]}, malformed {sent[1]}, "
          f"random {sent[2]}) on {len(targets)} endpoints; runner exit status {status}")
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; daemon "
          f"{'SCHED_FIFO ' + args.realtime if args.realtime else 'at normal priority'}")
    for name, figures in (("baseline", base), ("flood", flood)):
        print(f"{name:9s} " + " ".join(f"{key}={value:.1f}" if isinstance(value, float)
                                       else f"{key}={value}" for key, value in figures.items()))
    if base["ticks"]:
        print(f"late ticks per 1000: baseline {1e3 * base['late'] / base['ticks']:.1f}, "
              f"flood {1e3 * flood['late'] / max(flood['ticks'], 1):.1f}")
    return 0 if status == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
