"""The operator's tools (`python -m gcs_scripts`) as subprocesses against the real daemon in SITL.

One vehicle for the whole module: `tests.clients.vehicle.SitlVehicle` (the SITL runner in real
time and the daemon on its pty) with one `--gcs udpout` port for the tools, where each tool
listens with `--connect udpin:127.0.0.1:<port>`, and one for the observer the fixture keeps
listening. Every tool runs with `--timeout` and a subprocess time-out; nothing sleeps.

In real time on a loaded machine the daemon's 100 ms wall-clock MCU-link watchdog can fire (a
"MCU link lost" STATUSTEXT); the flying test then retries, as tests/clients does, and only on
that cause, which the observer must have seen.
"""

from __future__ import annotations

import struct
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from autopilot.core.autopilot import TickRecord
from autopilot.core.params import default_param_specs
from gcs_scripts.binlog import read_binlog
from gcs_scripts.formats import read_mission
from gcs_scripts.log_cmd import load_record
from gcs_scripts.mission_files import Item, write_plan
from gcs_scripts.param_cmd import read_param_file
from gcs_scripts.plot import FlightRecord
from tests.clients.vehicle import ROOT, SitlVehicle, is_heartbeat, is_link_notice

TOOL_TIMEOUT_S = 5.0
"""The tools' --timeout: for the vehicle's heartbeat (1 Hz) and each answer (s)."""
PROCESS_TIMEOUT_S = 60.0
"""Wall-clock limit of one tool process, a guard only: the tool's own waits end first (s)."""
FLY_ATTEMPTS = 3
GOTO_RATE_M_S = 0.15
"""The goto test's yo vertical rate (NAV_RATE_ECO; its default is 0.03 m/s)."""
DEFAULTS = {spec.name: spec.default for spec in default_param_specs()}
LOG_WAIT_HEARTBEATS = 5
"""Heartbeats (1 Hz) to wait at most for the daemon's tick log to hold the flight's ticks."""
MISSION = ROOT / "missions" / "depth_hold.toml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DEFAULT_PLOT_PX = (1200, 900)  # operator.md: plot --size, default 1200x900
ALT_HOLD = 2  # ArduSub custom modes
GUIDED = 4
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_CONDITION_DELAY = 112
MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT = 30
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SitlVehicle]:
    run = tmp_path_factory.mktemp("vehicle")
    sitl = SitlVehicle(run / "data", run / "logs")
    try:
        sitl.wait_heartbeat()
        yield sitl
    finally:
        status = sitl.stop()
    assert status == 0, f"runner exit status {status}; output:\n{sitl.output()[-4000:]}"


def gcs(vehicle: SitlVehicle, *args: str) -> subprocess.CompletedProcess[str]:
    """`python -m gcs_scripts ARGS --connect <the tools' port> --timeout 5`, finished."""
    argv = [sys.executable, "-m", "gcs_scripts", *args, "--connect", vehicle.client_url,
            "--timeout", f"{TOOL_TIMEOUT_S:g}"]
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True,
                          timeout=PROCESS_TIMEOUT_S, stdin=subprocess.DEVNULL, check=False)


def ok(vehicle: SitlVehicle, *args: str) -> str:
    """The stdout of a tool that must exit 0."""
    done = gcs(vehicle, *args)
    assert done.returncode == 0, (f"{' '.join(args)}: exit {done.returncode}\n"
                                  f"stdout: {done.stdout}\nstderr: {done.stderr}")
    return done.stdout


def assert_same_items(got: list[Item], sent: list[Item], what: str) -> None:
    assert len(got) == len(sent), f"{what}: {len(got)} items, {len(sent)} sent"
    for back, item in zip(got, sent, strict=True):
        assert back == item, f"{what}: item {item.seq}: {back} != {item}"


def test_upload_download_and_compare_item_by_item(vehicle: SitlVehicle, tmp_path: Path) -> None:
    sent = [item.as_float32() for item in read_mission(MISSION)]
    assert len(sent) == 18  # five depths down, four back, each a change and a hold
    upload = gcs(vehicle, "mission", "upload", str(MISSION))
    assert upload.returncode == 0, upload.stderr
    assert upload.stdout == f"vehicle accepted 18 items from {MISSION}\n"
    assert "uploading item 18/18\n" in upload.stderr
    for name in ("onboard.plan", "onboard.waypoints"):
        out = tmp_path / name
        assert ok(vehicle, "mission", "download", str(out)) == f"wrote 18 items to {out}\n"
        assert_same_items(read_mission(out), sent, name)


def _refused_files(tmp_path: Path) -> list[Path]:
    """Three items, the middle one a NAV_WAYPOINT: as .waypoints (written by hand, with the
    harmless line 0) and as .plan."""
    wpl = tmp_path / "waypoint.waypoints"
    wpl.write_text("QGC WPL 110\n"
                   "0\t0\t2\t112\t0\t0\t0\t0\t0\t0\t0\t1\n"
                   "1\t1\t3\t30\t0\t0\t0\t0\t0\t0\t-0.4\t1\n"
                   "2\t0\t3\t16\t0\t0\t0\t0\t0\t0\t-0.5\t1\n"
                   "3\t0\t2\t112\t5\t0\t0\t0\t0\t0\t0\t1\n")
    plan = tmp_path / "waypoint.plan"
    plan.write_text(write_plan([
        Item(0, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, 1, 1,
             0.0, 0.0, 0.0, 0.0, 0, 0, -0.4),
        Item(1, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_CMD_NAV_WAYPOINT, 0, 1,
             0.0, 0.0, 0.0, 0.0, 0, 0, -0.5),
        Item(2, MAV_FRAME_MISSION, MAV_CMD_CONDITION_DELAY, 0, 1, 5.0, 0.0, 0.0, 0.0, 0, 0, 0.0),
    ]))
    return [wpl, plan]


def test_a_refused_item_is_named_and_the_stored_mission_kept(vehicle: SitlVehicle,
                                                            tmp_path: Path) -> None:
    """Item 1 of 3 is refused: the tool must name item 1, not the last item it sent, and the
    vehicle must keep the mission it had."""
    before = ok(vehicle, "mission", "show")
    for path in _refused_files(tmp_path):
        done = gcs(vehicle, "mission", "upload", str(path))
        assert done.returncode == 1, f"{path.name}: exit {done.returncode}: {done.stdout}"
        assert done.stdout == ""
        assert done.stderr.endswith(
            "reefglider-gcs: vehicle refused item 1 (MAV_CMD_NAV_WAYPOINT): "
            "MAV_MISSION_UNSUPPORTED\n"), f"{path.name}: {done.stderr}"
    assert ok(vehicle, "mission", "show") == before


def test_param_save_then_load_restores_a_changed_value(vehicle: SitlVehicle,
                                                       tmp_path: Path) -> None:
    saved = tmp_path / "before.param"
    assert ok(vehicle, "param", "set", "MAX_DEPTH", "4.5").endswith(" -> 4.5\n")
    count_line = ok(vehicle, "param", "save", str(saved))
    entries = {e.name: e.value for e in read_param_file(saved.read_text(), str(saved))}
    assert count_line == f"saved {len(entries)} parameters to {saved}\n"
    assert entries["MAX_DEPTH"] == 4.5
    assert ok(vehicle, "param", "set", "MAX_DEPTH", "6") == "MAX_DEPTH: 4.5 -> 6\n"
    assert ok(vehicle, "param", "get", "MAX_DEPTH") == "MAX_DEPTH = 6\n"
    loaded = ok(vehicle, "param", "load", str(saved)).splitlines()
    assert loaded == ["MAX_DEPTH: 6 -> 4.5",
                      f"1 changed, {len(entries) - 1} already equal, 0 refused"]
    assert ok(vehicle, "param", "get", "MAX_DEPTH") == "MAX_DEPTH = 4.5\n"


def _target_depth(depth_m: float) -> Any:
    def accept(message: Any) -> bool:
        return bool(message.get_type() == "POSITION_TARGET_GLOBAL_INT"
                    and abs(-message.alt - depth_m) < 1e-3)

    return accept


def _fly_steps(vehicle: SitlVehicle, steps: list[tuple[str, ...]]
               ) -> tuple[int, list[subprocess.CompletedProcess[str]]]:
    """Run the tools from a ready vehicle, each after the last one ended; again (up to
    FLY_ATTEMPTS) only after the vehicle said its MCU link went silent. Returns the observer's
    mark before the successful attempt and its runs."""
    for attempt in range(1, FLY_ATTEMPTS + 1):
        vehicle.wait_standby()
        mark = vehicle.observer.mark()
        runs = [gcs(vehicle, *step) for step in steps]
        failed = [run for run in runs if run.returncode != 0]
        if not failed:
            return mark, runs
        link_lost = vehicle.observer.received(is_link_notice, since=mark)
        assert link_lost and attempt < FLY_ATTEMPTS, (
            f"attempt {attempt}: {failed[0].args[3:]}: {failed[0].stdout}{failed[0].stderr}")
        gcs(vehicle, "disarm", "--force")  # it may be under water
    raise AssertionError("unreachable: the last attempt asserts")


@pytest.fixture(scope="module")
def alt_hold_flight(vehicle: SitlVehicle) -> tuple[int, list[str]]:
    """arm, mode ALT_HOLD, depth 0.3 by the tools, then disarm: the observer's mark before the
    flight and each tool's stdout. One flight for the module's tests that read it (the answers,
    and the tick log it leaves)."""
    try:
        mark, runs = _fly_steps(vehicle, [("arm",), ("mode", "ALT_HOLD"), ("depth", "0.3")])
    finally:
        gcs(vehicle, "disarm", "--force")  # it may be under water
    return mark, [run.stdout for run in runs]


def test_arm_alt_hold_and_depth_are_answered(vehicle: SitlVehicle,
                                            alt_hold_flight: tuple[int, list[str]]) -> None:
    """arm, mode ALT_HOLD, depth 0.3: each tool says what the vehicle answered, and the
    observer sees the same. Tried again only after the vehicle said its MCU link went silent."""
    mark, (arm, mode, depth) = alt_hold_flight
    assert arm == ("vehicle answered MAV_CMD_COMPONENT_ARM_DISARM: MAV_RESULT_ACCEPTED\n"
                   "HEARTBEAT shows armed\n")
    assert mode == ("vehicle answered MAV_CMD_DO_SET_MODE: MAV_RESULT_ACCEPTED\n"
                    "HEARTBEAT shows mode ALT_HOLD\n")
    assert depth == "POSITION_TARGET_GLOBAL_INT shows target depth 0.300 m\n"
    vehicle.wait_for(lambda m: is_heartbeat(m) and m.custom_mode == ALT_HOLD,
                     TOOL_TIMEOUT_S, "HEARTBEAT in ALT_HOLD", since=mark)
    vehicle.wait_for(_target_depth(0.3), TOOL_TIMEOUT_S, "target depth 0.3 m", since=mark)


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the IHDR chunk of a PNG; asserts the signature and the chunk order."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert (length, kind) == (13, b"IHDR")
    assert data[-12:] == b"\x00\x00\x00\x00IEND\xaeB`\x82", "no IEND chunk at the end"
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def _flushed_record(vehicle: SitlVehicle, run: Path) -> FlightRecord:
    """The figure data of the run's tick log once it has the flight's targets (the daemon
    flushes the log at least once a second, so the last second may not be in the file yet):
    read again after each of the vehicle's next LOG_WAIT_HEARTBEATS heartbeats, then as it is."""
    for _ in range(LOG_WAIT_HEARTBEATS):
        record = load_record(run)
        if record.has("target_depth_m"):
            return record
        vehicle.wait_for(is_heartbeat, TOOL_TIMEOUT_S, "HEARTBEAT", since=vehicle.observer.mark())
    return load_record(run)


def test_plot_of_the_run_writes_the_figure(vehicle: SitlVehicle, tmp_path: Path,
                                           alt_hold_flight: tuple[int, list[str]]) -> None:
    """The run's log folder (the daemon writes log.bin and gcs.tlog there, flushed each
    second) gives a PNG of the documented size; the tick log of the ALT_HOLD flight holds every
    panel's data and every column of the tick record, and a .tlog plot takes --size."""
    runs = [p for p in vehicle.log_dir.iterdir() if p.is_dir()]
    assert len(runs) == 1, runs
    record = _flushed_record(vehicle, runs[0])
    ticks = read_binlog(runs[0] / "log.bin")
    assert ticks.columns == TickRecord.columns() and len(ticks.data) > 50
    missing = [name for name in ("depth_m", "target_depth_m", "roll_deg", "target_roll_deg",
                                 "pitch_deg", "target_pitch_deg", "yaw_deg", "piston_fl_mm",
                                 "piston_fr_mm") if not record.has(name)]
    assert not missing, f"the tick log gives no {missing}"
    figure = tmp_path / "run.png"
    track = tmp_path / "run-track.png"  # the log has the position estimate's columns
    assert ok(vehicle, "plot", str(runs[0]), "-o", str(figure)) == (
        f"wrote {figure} (1200x900 px)\nwrote {track} (horizontal track)\n")
    assert track.stat().st_size > 0
    assert _png_size(figure) == DEFAULT_PLOT_PX
    small = tmp_path / "tlog.png"
    ok(vehicle, "plot", str(runs[0] / "gcs.tlog"), "-o", str(small), "--size", "640x480")
    assert _png_size(small) == (640, 480)


def _is_text(start: str) -> Any:
    def accept(message: Any) -> bool:
        return bool(message.get_type() == "STATUSTEXT" and message.text.startswith(start))

    return accept


def test_goto_is_a_guided_position_target_on_the_daemon(vehicle: SitlVehicle,
                                                        tmp_path: Path) -> None:
    """goto X Y: MAV_CMD_DO_REPOSITION switches the armed daemon to GUIDED and glides there
    (dead reckoning as the position source: SITL's default --fixes none); the stored mission
    is not replaced. Tried again only after the vehicle said its MCU link went silent. Armed in
    ALT_HOLD: armed in STABILIZE, the pause between the arm and goto tools (each its own
    process and heartbeat) can outlast FS_GCS_TIMEOUT, and the GCS failsafe then holds. The
    yo's vertical rate is GOTO_RATE_M_S (NAV_RATE_ECO, loaded with NAV_DR_ENABLE by one tool):
    its depth target reaches 0.6 m from the surface in 4 s rather than the default's 20."""
    before = ok(vehicle, "mission", "show")
    guided, restore = tmp_path / "guided.param", tmp_path / "restore.param"
    guided.write_text(f"NAV_DR_ENABLE 1\nNAV_RATE_ECO {GOTO_RATE_M_S:g}\n")
    restore.write_text("".join(f"{name} {DEFAULTS[name]:g}\n"
                               for name in ("NAV_DR_ENABLE", "NAV_RATE_ECO")))
    try:
        ok(vehicle, "param", "load", str(guided))
        mark, runs = _fly_steps(vehicle, [("mode", "ALT_HOLD"), ("arm",),
                                           ("goto", "1", "0.5", "--depth", "0.6")])
        assert runs[2].stdout == (
            "vehicle answered MAV_CMD_DO_REPOSITION: MAV_RESULT_ACCEPTED\n"
            "GUIDED: gliding to x 1 m, y 0.5 m at 0.6 m, then holding there\n")
        vehicle.wait_for(lambda m: is_heartbeat(m) and m.custom_mode == GUIDED,
                         TOOL_TIMEOUT_S, "HEARTBEAT in GUIDED", since=mark)
        vehicle.wait_for(_is_text("Guided: to 1.00 N 0.50 E at 0.60 m"), TOOL_TIMEOUT_S,
                         "the vehicle saying where it glides", since=mark)
        vehicle.wait_for(_target_depth(0.6), 30.0, "the yo's depth target", since=mark)
        assert ok(vehicle, "mission", "show") == before
    finally:
        gcs(vehicle, "disarm", "--force")
        gcs(vehicle, "param", "load", str(restore))
