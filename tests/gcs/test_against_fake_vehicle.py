"""The tools against a small fake vehicle on loopback UDP: mission and parameter round trips,
refusals reported with the vehicle's reason, command ACKs."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs_scripts.__main__ import main
from gcs_scripts.formats import read_mission
from gcs_scripts.param_cmd import read_param_file
from tests.gcs.fake_vehicle import FakeVehicle

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
LINK = ["--timeout", "2"]


def test_upload_then_download_gives_the_same_items(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    source = MISSIONS / "roll_sawtooth.toml"
    with FakeVehicle() as vehicle:
        assert main(["mission", "upload", str(source), "--connect", vehicle.url, *LINK]) == 0
        out = tmp_path / "back.plan"
        assert main(["mission", "download", str(out), "--connect", vehicle.url, *LINK]) == 0
        assert len(vehicle.state.mission) == 10
        assert main(["mission", "clear", "--connect", vehicle.url, *LINK]) == 0
        assert vehicle.state.mission == []
    sent = [item.as_float32() for item in read_mission(source)]
    assert read_mission(out) == sent
    captured = capsys.readouterr()
    assert "uploading item 10/10\n" in captured.err
    assert "vehicle accepted 10 items" in captured.out


def test_a_refused_item_is_named_with_the_reason(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    plan = tmp_path / "m.waypoints"
    plan.write_text("QGC WPL 110\n0\t0\t2\t112\t0\t0\t0\t0\t0\t0\t0\t1\n"
                    "1\t1\t3\t30\t0\t0\t0\t0\t0\t0\t-0.5\t1\n"
                    "2\t0\t3\t16\t0\t0\t0\t0\t0\t0\t-1\t1\n")
    with FakeVehicle() as vehicle:
        assert main(["mission", "upload", str(plan), "--connect", vehicle.url, *LINK]) == 1
    assert capsys.readouterr().err.endswith(
        "reefglider-gcs: vehicle refused item 1 (MAV_CMD_NAV_WAYPOINT): "
        "MAV_MISSION_UNSUPPORTED\n")


def test_param_save_then_load_restores_a_changed_value(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    saved = tmp_path / "before.param"
    with FakeVehicle() as vehicle:
        url = ["--connect", vehicle.url, *LINK]
        assert main(["param", "save", str(saved), *url]) == 0
        assert main(["param", "set", "depth_kp", "1.25", *url]) == 0
        assert vehicle.state.params["DEPTH_KP"] == 1.25
        assert main(["param", "load", str(saved), *url]) == 0
        assert vehicle.state.params["DEPTH_KP"] == pytest.approx(0.8)
        assert main(["param", "show", "DEPTH*", *url]) == 0
    entries = {e.name: e.value for e in read_param_file(saved.read_text())}
    assert entries == pytest.approx({"DEPTH_KP": 0.8, "MAX_DEPTH": 12.0, "MIS_END_ACTION": 1.0,
                                     "SYSID_THISMAV": 1.0})
    out = capsys.readouterr().out
    assert "DEPTH_KP: 0.8 -> 1.25" in out
    assert "DEPTH_KP: 1.25 -> 0.8" in out
    assert "1 changed, 3 already equal, 0 refused" in out
    assert "DEPTH_KP         0.8\n" in out


def test_param_load_reports_every_refusal_and_goes_on(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    wanted = tmp_path / "wanted.param"
    wanted.write_text("MAX_DEPTH,50\nSYSID_THISMAV,7\nNO_SUCH,1\nDEPTH_KP,0.5\n")
    with FakeVehicle() as vehicle:
        assert main(["param", "load", str(wanted), "--connect", vehicle.url, *LINK]) == 1
        assert vehicle.state.params["DEPTH_KP"] == 0.5
        assert vehicle.state.params["MAX_DEPTH"] == 12.0
        assert main(["param", "set", "MAX_DEPTH", "30", "--connect", vehicle.url, *LINK]) == 1
    captured = capsys.readouterr()
    assert f"{wanted}:1: MAX_DEPTH = 50 refused: MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE" in \
        captured.out
    assert f"{wanted}:2: SYSID_THISMAV = 7 refused: MAV_PARAM_ERROR_READ_ONLY" in captured.out
    assert f"{wanted}:3: NO_SUCH: no such parameter on the vehicle" in captured.out
    assert "1 changed, 0 already equal, 3 refused" in captured.out
    assert "reefglider-gcs: 3 of 4 values refused" in captured.err
    assert ("vehicle refused MAX_DEPTH = 30: MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE"
            in captured.err)


def test_arm_mode_and_a_refusal_with_the_vehicles_reason(
        capsys: pytest.CaptureFixture[str]) -> None:
    with FakeVehicle() as vehicle:
        url = ["--connect", vehicle.url, *LINK]
        assert main(["mode", "alt_hold", *url]) == 0
        assert vehicle.state.custom_mode == 2
        assert main(["arm", *url]) == 0
        assert vehicle.state.armed
        vehicle.state.armed, vehicle.state.refuse_arm = False, "Arm: MCU link down"
        assert main(["arm", *url]) == 1
        assert main(["start", *url]) == 1
    captured = capsys.readouterr()
    assert "vehicle answered MAV_CMD_DO_SET_MODE: MAV_RESULT_ACCEPTED" in captured.out
    assert "HEARTBEAT shows mode ALT_HOLD" in captured.out
    assert "HEARTBEAT shows armed" in captured.out
    assert ("reefglider-gcs: MAV_RESULT_TEMPORARILY_REJECTED (Arm: MCU link down)"
            in captured.err)
    assert "reefglider-gcs: MAV_RESULT_UNSUPPORTED\n" in captured.err


def test_depth_needs_a_target_mode(capsys: pytest.CaptureFixture[str]) -> None:
    with FakeVehicle() as vehicle:
        assert main(["depth", "0.5", "--connect", vehicle.url, *LINK]) == 1
        assert main(["attitude", "0", "-15", "--connect", vehicle.url, *LINK]) == 1
    err = capsys.readouterr().err
    assert err.count("vehicle is in MANUAL; it takes targets in GUIDED or ALT_HOLD") == 2


def test_depth_and_attitude_are_confirmed_from_the_targets_the_vehicle_reports(
        capsys: pytest.CaptureFixture[str]) -> None:
    with FakeVehicle() as vehicle:
        vehicle.state.custom_mode = 4
        assert main(["depth", "0.35", "--connect", vehicle.url, *LINK]) == 0
        assert main(["attitude", "5", "-15", "--connect", vehicle.url, *LINK]) == 0
    out = capsys.readouterr().out
    assert "POSITION_TARGET_GLOBAL_INT shows target depth 0.350 m" in out
    assert "ATTITUDE_TARGET shows roll 5.0 deg, pitch -15.0 deg" in out


def test_a_refusal_without_param_error_quotes_the_echoed_old_value(
        capsys: pytest.CaptureFixture[str]) -> None:
    with FakeVehicle() as vehicle:
        vehicle.state.send_param_error = False
        assert main(["param", "set", "MAX_DEPTH", "30", "--connect", vehicle.url, *LINK]) == 1
    assert capsys.readouterr().err == (
        "reefglider-gcs: vehicle refused MAX_DEPTH = 30: the vehicle kept 12\n")


def test_monitor_once_prints_one_frame(capsys: pytest.CaptureFixture[str]) -> None:
    with FakeVehicle() as vehicle:
        assert main(["monitor", "--once", "--connect", vehicle.url, "--timeout", "0.3"]) == 0
    frame = capsys.readouterr().out.splitlines()
    assert frame[0].startswith(f"ReefGlider  {vehicle.url}  heartbeat")
    assert frame[1].startswith("mode   MANUAL     disarmed  (STANDBY)")
    assert frame[5] == "yaw      17.2 deg"  # 0.3 rad from the fake's ATTITUDE
    # Every packet counts, also the VFR_HUD the view does not show: none looks lost.
    assert frame[10].startswith("link   ") and frame[10].endswith(" 0 lost (0.0 %)")


def test_log_list_and_a_download_that_recovers_lost_chunks(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = [bytes(range(256)) * 40, bytes(900)]  # 10240 bytes; 900 = 10 full chunks
    with FakeVehicle() as vehicle:
        vehicle.state.logs = list(logs)
        assert main(["log", "list", "--connect", vehicle.url, *LINK]) == 0
        listed = capsys.readouterr().out
        assert "2 logs on the vehicle" in listed
        assert "   1      0.001 MB  2026-12-11 14:40:01 UTC" in listed
        vehicle.state.lose_chunks = {3, 4, 50}
        out = tmp_path / "dive.bin"
        assert main(["log", "download", "0", "-o", str(out), "--connect", vehicle.url,
                     *LINK]) == 0
        assert out.read_bytes() == logs[0]
        assert f"wrote log 0 to {out} (10240 bytes" in capsys.readouterr().out
        # A full last chunk and then silence (as ArduPilot does): asking for the rest gets
        # the LOG_DATA of count 0 that ends it.
        assert main(["log", "download", "1", "-o", str(out), "--connect", vehicle.url,
                     *LINK]) == 0
        assert out.read_bytes() == logs[1]
        assert main(["log", "download", "5", "--connect", vehicle.url, *LINK]) == 1
    assert "no log 5 on the vehicle (2 logs: ids 0 to 1)" in capsys.readouterr().err
