"""SITL fix sources and the companion's messages: rates, noise, latency, volume, the wire."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm

from sitl.__main__ import build_parser, config_from_args
from sitl.companion import SITL_ORIGIN_DEG, Companion
from sitl.fix_sources import SOURCES, SimulatedFix, fix_source


def _fixes(name: str, seconds: float, north: float = 0.0) -> list[tuple[float, SimulatedFix]]:
    source = fix_source(name, seed=3)
    assert source is not None
    out = []
    for k in range(round(seconds / 0.02)):
        t = k * 0.02
        out += [(t, fix) for fix in source.sample(t, north, 0.0, 1.0)]
    return out


def test_apriltag_is_10_hz_2_cm_in_the_tank_frame_and_only_inside_it() -> None:
    fixes = _fixes("apriltag", 20.0)
    assert len(fixes) == pytest.approx(200, abs=2)
    errors = np.array([(f.north_m - 0.75, f.east_m - 0.75) for _, f in fixes])
    np.testing.assert_allclose(np.std(errors, axis=0), 0.02, rtol=0.2)
    assert all(arrived == fix.t_s for arrived, fix in fixes)  # no latency
    assert _fixes("apriltag", 5.0, north=1.0) == []  # 1.75 m: outside the 1.5 m tank


def test_usbl_is_1_hz_30_cm_and_a_second_late() -> None:
    fixes = _fixes("usbl", 30.0)
    assert len(fixes) == 29
    assert all(math.isclose(arrived - fix.t_s, 1.0, abs_tol=0.021) for arrived, fix in fixes)
    errors = np.array([f.north_m for _, f in fixes])
    assert 0.15 < float(np.std(errors)) < 0.5
    assert fix_source("none", seed=1) is None
    assert set(SOURCES) == {"apriltag", "usbl", "none"}


def test_the_companion_sends_the_standard_messages_stamped_with_the_fix_time() -> None:
    fix = SimulatedFix(12.34, 0.8, 0.7, 1.5, 0.02)
    vision = Companion(1, "apriltag").message(fix)
    assert vision.get_msgId() == apm.MAVLINK_MSG_ID_VISION_POSITION_ESTIMATE
    assert (vision.usec, vision.x, vision.y, vision.z) == (12_340_000, 0.8, 0.7, 1.5)
    assert vision.covariance[0] == vision.covariance[6] == pytest.approx(0.0004)
    gps = Companion(1, "usbl").message(SimulatedFix(5.0, 100.0, 0.0, 2.0, 0.3))
    assert gps.get_msgId() == apm.MAVLINK_MSG_ID_GPS_INPUT
    assert gps.time_usec == 5_000_000 and gps.fix_type == apm.GPS_FIX_TYPE_3D_FIX
    assert gps.lon == round(SITL_ORIGIN_DEG[1] * 1e7)
    np.testing.assert_allclose((gps.lat / 1e7 - SITL_ORIGIN_DEG[0]) * 110_800, 100.0, rtol=0.01)
    assert gps.horiz_accuracy == pytest.approx(0.3 * math.sqrt(2.0))
    with pytest.raises(ValueError):
        Companion(1, "none")


def test_fixes_and_current_on_the_command_line() -> None:
    config = config_from_args(build_parser().parse_args(
        ["--fixes", "usbl", "--current", "0,0.02"]))
    assert (config.fixes, config.current_ned_m_s) == ("usbl", (0.0, 0.02, 0.0))
    config = config_from_args(build_parser().parse_args([]))
    assert (config.fixes, config.current_ned_m_s) == ("none", (0.0, 0.0, 0.0))
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--fixes", "sonar"])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--current", "0.02"])
