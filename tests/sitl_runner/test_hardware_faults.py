"""Hardware fault injection: each fault does what sitl.hardware_faults says, and goes when its
window ends."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.link_contract import CommandFlags, PistonCommand, SensorFrame
from autopilot.model.vehicle import load_vehicle
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived, TickGap
from sitl.__main__ import build_parser, config_from_args
from sitl.faults import FaultyLine, LinkFaults
from sitl.hardware_faults import FaultKind, HardwareFault, HardwareFaultPlan, parse_fault
from sitl.mcu_emulator import McuEmulator
from sitl.plant import PlantConfig
from sitl.simulated_mcu import SimulatedMcu
from sitl.simulation import Simulation

TARGETS_MM = (60.0, 60.0, 60.0, 60.0)


def _simulation(*faults: HardwareFault, start_depth_m: float | None = 1.0) -> Simulation:
    mcu = SimulatedMcu(load_vehicle(), PlantConfig(), seed=3, start_depth_m=start_depth_m)
    line = FaultyLine(LinkFaults(), np.random.Generator(np.random.PCG64(4)))
    return Simulation(mcu, McuEmulator(), line, hardware=HardwareFaultPlan(faults))


class _Daemon:
    """The daemon's link end answering every frame with fixed targets, keeping what it saw."""

    def __init__(self) -> None:
        self.link = McuLink(timeout_s=1e9)
        self.frames: list[SensorFrame] = []
        self.gaps: list[TickGap] = []

    def answer(self, data: bytes, now: float) -> bytes:
        self.link.receive_data(data, now)
        for event in self.link.events_received():
            if isinstance(event, SensorFrameReceived):
                self.frames.append(event.frame)
                self.link.send_command(PistonCommand(event.frame.tick, TARGETS_MM,
                                                     CommandFlags.ARMED))
            elif isinstance(event, TickGap):
                self.gaps.append(event)
        return self.link.data_to_send()


def _fly(sim: Simulation, daemon: _Daemon, seconds: float) -> None:
    for _ in range(round(seconds / SimulatedMcu.TICK_S)):
        sim.receive(daemon.answer(sim.transmit(), sim.t_s))
        assert sim.command_in()
        sim.advance()


@pytest.mark.parametrize(("spec", "expected"), [
    ("mcu-reboot@60", HardwareFault(FaultKind.MCU_REBOOT, 60.0)),
    ("stuck-pressure@30-90", HardwareFault(FaultKind.STUCK_PRESSURE, 30.0, 90.0)),
    ("stuck-imu@5", HardwareFault(FaultKind.STUCK_IMU, 5.0)),
    ("piston-stuck:br@20-80", HardwareFault(FaultKind.PISTON_STUCK, 20.0, 80.0, piston=2)),
    ("leak@10-20", HardwareFault(FaultKind.LEAK, 10.0, 20.0)),
    ("brownout:10.4@100-160", HardwareFault(FaultKind.BROWNOUT, 100.0, 160.0, volts=10.4)),
])
def test_fault_specs_parse(spec: str, expected: HardwareFault) -> None:
    assert parse_fault(spec) == expected


@pytest.mark.parametrize(("spec", "says"), [
    ("leak", "KIND"), ("flood@1", "unknown kind"), ("leak@a", "numbers"),
    ("piston-stuck:XX@1", "name the piston"), ("brownout@1", "sagged voltage"),
    ("mcu-reboot@1-2", "instant"), ("leak@5-2", "after the start"), ("leak:3@1", "no argument"),
])
def test_bad_fault_specs_say_what_is_wrong(spec: str, says: str) -> None:
    with pytest.raises(ValueError, match=says):
        parse_fault(spec)


def test_the_command_line_carries_faults_to_the_run() -> None:
    args = build_parser().parse_args(["--fault", "leak@1-2", "--fault", "mcu-reboot@3"])
    assert config_from_args(args).hardware == (HardwareFault(FaultKind.LEAK, 1.0, 2.0),
                                               HardwareFault(FaultKind.MCU_REBOOT, 3.0))
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--fault", "flood@1"])


def test_mcu_reboot_restarts_tick_time_and_watchdog_and_the_plant_goes_on() -> None:
    sim = _simulation(HardwareFault(FaultKind.MCU_REBOOT, 2.0))
    daemon = _Daemon()
    _fly(sim, daemon, 2.0)
    assert sim.mcu_reboots == 1 and sim.wire_tick == 0 and sim.tick == 100
    assert sim.emulator.effective_targets(sim.t_s)[2], "boot state: watchdog surfacing"
    _fly(sim, daemon, 1.0)
    ticks = [f.tick for f in daemon.frames]
    assert ticks[:100] == list(range(100)) and ticks[100:] == list(range(50))
    assert daemon.frames[100].mcu_time_us == 0
    assert daemon.gaps == [TickGap(expected=100, got=0)]
    assert not sim.emulator.watchdog_active, "the first answer after the reboot is obeyed"


def test_stuck_pressure_freezes_both_channels_bit_for_bit_until_its_end() -> None:
    sim = _simulation(HardwareFault(FaultKind.STUCK_PRESSURE, 1.0, 3.0))
    daemon = _Daemon()
    _fly(sim, daemon, 4.0)
    before = daemon.frames[:50]
    stuck = daemon.frames[50:150]
    after = daemon.frames[150:]
    assert len({(f.pressure_pa, f.temperature_c) for f in stuck}) == 1
    assert len({f.pressure_pa for f in before}) > 5, "a live Bar30 is noisy in still water"
    assert len({f.pressure_pa for f in after}) > 5
    assert len({f.rate_body_rad_s for f in stuck}) > 5, "only the Bar30 is stuck"


def test_stuck_imu_freezes_attitude_and_rates() -> None:
    sim = _simulation(HardwareFault(FaultKind.STUCK_IMU, 1.0))
    daemon = _Daemon()
    _fly(sim, daemon, 3.0)
    assert len({(f.quat_wxyz, f.rate_body_rad_s) for f in daemon.frames[50:]}) == 1
    assert len({f.rate_body_rad_s for f in daemon.frames[:50]}) > 5


def test_a_jammed_piston_stays_while_the_others_follow_and_frees_at_the_end() -> None:
    sim = _simulation(HardwareFault(FaultKind.PISTON_STUCK, 0.0, 6.0, piston=1))
    daemon = _Daemon()
    _fly(sim, daemon, 5.0)
    motors = [p.motor_mm for p in sim.mcu.state.pistons]
    assert motors[1] == pytest.approx(50.0, abs=0.5)
    assert all(m > 55.0 for i, m in enumerate(motors) if i != 1)
    assert daemon.frames[-1].piston_mm[1] == pytest.approx(50.0, abs=0.2)
    _fly(sim, daemon, 4.0)
    assert sim.mcu.state.pistons[1].motor_mm > 55.0


def test_leak_and_brownout_windows_set_and_clear() -> None:
    sim = _simulation(HardwareFault(FaultKind.LEAK, 1.0, 2.0),
                      HardwareFault(FaultKind.BROWNOUT, 1.0, 2.0, volts=9.5))
    daemon = _Daemon()
    _fly(sim, daemon, 3.0)
    leak = [f.leak for f in daemon.frames]
    volts = [f.battery_v for f in daemon.frames]
    assert leak == [False] * 50 + [True] * 50 + [False] * 50
    assert max(volts[50:100]) == 9.5
    assert min(volts[:50] + volts[100:]) > 11.0
