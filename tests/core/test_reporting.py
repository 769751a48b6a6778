"""Reporting: the status and the tick record are pure functions of one snapshot."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.core.failsafe import Failsafe
from autopilot.core.health import Health
from autopilot.core.reporting import Snapshot, TickRecord, battery_pct, record_of, status_of
from autopilot.core.setpoints import Targets
from autopilot.core.state import Mode, SystemState
from autopilot.link_contract import CommandFlags, PistonCommand
from tests.core.fakes import frame
from tests.core.pieces import estimate

HEALTHY = Health(imu_fresh=True, depth_fresh=True, mcu_link_up=True)


def _snapshot(**changes: object) -> Snapshot:
    base = Snapshot(
        frame=frame(500, depth_m=1.0), estimate=estimate(), surface_pressure_pa=101325.0,
        mode=Mode.ALT_HOLD, armed=True, targets=Targets(1.5, 0.0, 0.1),
        command=PistonCommand(500, (40.0, 41.0, 42.0, 43.0), CommandFlags.ARMED), failsafes=(),
        failsafe_bits=0, acting=False, health=HEALTHY, mission_current=2, mission_paused=False,
        battery_empty_v=10.0, battery_full_v=12.6, controller=1, hovering=False,
    )
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def test_status_before_the_first_frame_is_boot_with_nothing_measured() -> None:
    status = status_of(_snapshot(frame=None, estimate=None, command=None, armed=False,
                                 mode=Mode.MANUAL, health=Health(False, False, False)))
    assert status.system_state is SystemState.BOOT and status.time_s == 0.0
    assert math.isnan(status.depth_m) and status.battery_remaining_pct == -1
    assert status.target_depth_m is None and status.target_roll_rad is None
    assert all(math.isnan(mm) for mm in status.piston_command_mm)


def test_status_targets_follow_the_modes_traits_and_failsafes_make_it_critical() -> None:
    held = status_of(_snapshot())
    assert (held.target_depth_m, held.target_pitch_rad) == (1.5, 0.1)
    assert held.system_state is SystemState.ACTIVE and held.battery_remaining_pct == 77
    stabilize = status_of(_snapshot(mode=Mode.STABILIZE))
    assert stabilize.target_depth_m is None and stabilize.target_pitch_rad == 0.1
    leak = status_of(_snapshot(failsafes=(Failsafe.LEAK,), failsafe_bits=8, acting=True))
    assert leak.system_state is SystemState.CRITICAL and leak.failsafes == ("LEAK",)
    assert status_of(_snapshot(armed=False)).system_state is SystemState.STANDBY


def test_the_record_is_the_snapshot_flat_in_column_order() -> None:
    record = record_of(_snapshot(mode=Mode.MANUAL), None, np.array([1.0, 2.0, 3.0, 4.0]))
    row = dict(zip(TickRecord.columns(), record.row(), strict=True))
    assert row["tick"] == 500 and row["mode"] == int(Mode.MANUAL) and row["mission_seq"] == 2
    assert math.isnan(row["target_depth_m"]), "MANUAL has no depth target"
    assert (row["alloc_fl_mm"], row["cmd_fr_mm"]) == (1.0, 43.0)
    assert math.isnan(row["want_z_n"]) and row["depth_out_mm"] == 0.0, "no controller ran"


def test_battery_percentage() -> None:
    assert battery_pct(11.3, 10.0, 12.6) == 50
    assert battery_pct(13.0, 10.0, 12.6) == 100 and battery_pct(9.0, 10.0, 12.6) == 0
    assert battery_pct(math.nan, 10.0, 12.6) == -1 and battery_pct(11.0, 12.0, 11.0) == -1
