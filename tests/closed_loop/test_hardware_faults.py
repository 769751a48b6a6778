"""Item 3 of issue 14 end to end: each hardware fault injected into the SITL vehicle (plant,
sensors, the MCU's end of the link and its watchdog, all on the wire through `McuLink`), the core
answering it with its failsafe, its message, its mark in the tick log (`failsafe_bits`) and its
clearing once the cause goes. Plus what disarmed means for the vehicle (docs/safety.md)."""

from __future__ import annotations

import numpy as np

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.failsafe import Failsafe
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.state import Mode
from autopilot.model.vehicle import load_vehicle
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.faults import FaultyLine, LinkFaults
from sitl.hardware_faults import FaultKind, HardwareFault, HardwareFaultPlan
from sitl.mcu_emulator import McuEmulator
from sitl.plant import Perturbation, PlantConfig
from sitl.simulated_mcu import SimulatedMcu
from sitl.simulation import Simulation
from tests.closed_loop.harness import PERTURBED, Loop


class FaultLoop:
    """Core and SITL vehicle in lockstep over the real MCU-link bytes, with hardware faults.

    The vehicle boots at rest at `start_depth_m` with its pistons at the perturbed plant's
    neutral (81 mm), holding them until it is armed (DISARM_FLOAT 0, so that it does not float
    up before the test begins).
    """

    def __init__(self, *faults: HardwareFault, params: dict[str, float] | None = None,
                 seed: int = 2, start_depth_m: float | None = 1.0) -> None:
        model = load_vehicle()
        plant = PlantConfig(perturbation=PERTURBED, floor_depth_m=None)
        self.params = ParamStore(default_param_specs())
        self.params.set("DISARM_FLOAT", 0)
        for name, value in (params or {}).items():
            self.params.set(name, value)
        mcu = SimulatedMcu(model, plant, seed=seed, start_depth_m=start_depth_m,
                           pistons_mm=(81.0, 81.0, 81.0, 81.0))
        line = FaultyLine(LinkFaults(), np.random.Generator(np.random.PCG64(seed)))
        self.sim = Simulation(mcu, McuEmulator(), line, hardware=HardwareFaultPlan(faults))
        self.link = McuLink(timeout_s=1e9)
        self.autopilot = Autopilot(model, self.params)
        self.boot_depth_m = mcu.state.depth_m
        self.records: list[TickRecord] = []
        self.messages: list[tuple[float, str]] = []
        self.depth_m: list[float] = []

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / SimulatedMcu.TICK_S)):
            self.link.receive_data(self.sim.transmit(), self.sim.t_s)
            for event in self.link.events_received():
                if isinstance(event, SensorFrameReceived):
                    result = self.autopilot.tick(event.frame)
                    self.link.send_command(result.command)
                    self.records.append(result.record)
            self.sim.receive(self.link.data_to_send())
            self.sim.advance()
            self.depth_m.append(self.sim.mcu.state.depth_m - self.boot_depth_m)
            self.messages.extend((self.sim.t_s, m.text) for m in self.autopilot.drain_messages())

    def hold_depth(self) -> None:
        """Wait for the BNO055 to calibrate, arm, hold the depth of the boot (ALT_HOLD)."""
        self.run(7.0)
        assert self.autopilot.request_arm(True, False).accepted
        assert self.autopilot.request_mode(Mode.ALT_HOLD).accepted

    def texts(self) -> list[str]:
        return [text for _, text in self.messages]

    def logged(self, failsafe: Failsafe) -> np.ndarray:
        """The tick log's failsafe bit for `failsafe`, per tick."""
        bits = np.array([r.failsafe_bits for r in self.records])
        return (bits >> failsafe.value) & 1


def _fault_run(*faults: HardwareFault, seconds: float = 25.0,
               params: dict[str, float] | None = None) -> FaultLoop:
    """Hold depth from 7 s, the faults from 10 s on, until `seconds` of vehicle time."""
    loop = FaultLoop(*faults, params=params)
    loop.hold_depth()
    loop.run(seconds - 7.0)
    return loop


def test_a_leak_surfaces_the_vehicle_and_clears_when_dry() -> None:
    loop = _fault_run(HardwareFault(FaultKind.LEAK, 10.0, 20.0))
    assert "Failsafe: leak detected, surfacing" in loop.texts()
    assert "Failsafe cleared: leak detected" in loop.texts()
    assert loop.autopilot.status().mode is Mode.SURFACE, "clearing does not undo SURFACE"
    assert loop.logged(Failsafe.LEAK).sum() == 10 * 50, "10 s in the tick log"
    assert loop.depth_m[-1] < loop.depth_m[round(10.0 / 0.02)] - 0.1, "it is coming up"


def test_a_stuck_bar30_is_caught_in_2_s_while_steady_water_before_it_never_was() -> None:
    loop = _fault_run(HardwareFault(FaultKind.STUCK_PRESSURE, 10.0, 15.0), seconds=16.0)
    caught = [t for t, text in loop.messages if text == "Failsafe: depth sensor stuck, surfacing"]
    assert len(caught) == 1 and 11.9 <= caught[0] <= 12.2
    assert "Failsafe cleared: depth sensor stuck" in loop.texts()
    assert loop.logged(Failsafe.DEPTH_STUCK)[: round(10.0 / 0.02)].sum() == 0
    assert loop.autopilot.status().mode is Mode.SURFACE


def test_a_stuck_imu_is_caught_and_cleared() -> None:
    loop = _fault_run(HardwareFault(FaultKind.STUCK_IMU, 10.0, 15.0), seconds=16.0)
    assert "Failsafe: IMU stuck, surfacing" in loop.texts()
    assert "Failsafe cleared: IMU stuck" in loop.texts()
    assert loop.logged(Failsafe.IMU_STUCK)[: round(10.0 / 0.02)].sum() == 0


def test_a_jammed_piston_is_named_and_the_vehicle_surfaces_on_the_other_three() -> None:
    loop = _fault_run(HardwareFault(FaultKind.PISTON_STUCK, 10.0, 25.0, piston=1),
                      seconds=35.0)
    assert any(text.startswith("Failsafe: piston BL not following") for text in loop.texts())
    assert loop.autopilot.status().mode is Mode.SURFACE
    assert "Failsafe cleared: piston not following" in loop.texts()
    assert loop.depth_m[-1] < loop.depth_m[round(10.0 / 0.02)] - 0.1, "coming up"
    pistons = [p.motor_mm for p in loop.sim.mcu.state.pistons]
    assert pistons[1] > 95.0, "freed at 25 s, it went out too"


def test_a_browning_out_battery_surfaces_after_the_timer_and_a_dip_does_not() -> None:
    quick = {"BATT_LOW_TIMER": 3.0}
    dip = _fault_run(HardwareFault(FaultKind.BROWNOUT, 10.0, 12.0, volts=9.0), seconds=14.0,
                     params=quick)
    assert not any("battery" in text for text in dip.texts()), "2 s under a 3 s timer"
    loop = _fault_run(HardwareFault(FaultKind.BROWNOUT, 10.0, 16.0, volts=9.5), seconds=21.0,
                      params=quick)
    texts = loop.texts()
    assert "Failsafe: battery low, warning" in texts
    assert "Failsafe: battery critical, surfacing" in texts
    assert "Failsafe cleared: battery critical" in texts
    assert loop.logged(Failsafe.BATT_CRIT).sum() > 0


def test_the_mcu_rebooting_mid_dive_is_accepted_and_the_dive_goes_on() -> None:
    loop = _fault_run(HardwareFault(FaultKind.MCU_REBOOT, 10.0), seconds=16.0)
    assert loop.sim.mcu_reboots == 1
    (reboot,) = [text for text in loop.texts() if text.startswith("MCU rebooted")]
    assert reboot == "MCU rebooted (tick 499 -> 0), resumed"
    status = loop.autopilot.status()
    assert status.armed and status.mode is Mode.ALT_HOLD and status.failsafes == ()
    times = np.array([r.t_s for r in loop.records])
    assert np.allclose(np.diff(times), 0.02), "vehicle time continuous over the reboot"
    assert max(abs(d) for d in loop.depth_m[-100:]) < 0.05, "still holding its depth"


def test_disarmed_at_the_surface_it_floats_where_neutral_pistons_sank() -> None:
    """The issue's `make sim` finding on the default plant: armed (MANUAL, the pistons at the
    trim) and disarmed at the surface, then 30 s: held, it keeps the trim's slight sink; out,
    it rises to float higher."""
    sank = {}
    for float_on in (0, 1):
        loop = Loop(perturbation=Perturbation(), params={"DISARM_FLOAT": float(float_on)},
                    pistons_mm=(50.0, 50.0, 50.0, 50.0))
        loop.run(7.0)
        assert loop.autopilot.request_arm(True, False).accepted
        loop.run(5.0)  # MANUAL, sticks neutral: the pistons go towards the trim
        assert loop.autopilot.request_arm(False, False).accepted
        start = loop.truth[-1][1]
        loop.run(30.0)
        sank[float_on] = loop.truth[-1][1] - start
        pistons = loop.mcu.state.pistons
        if float_on:
            assert all(p.motor_mm > 99.0 for p in pistons), "all out"
    print(f"\ndisarmed at the surface, 30 s later: pistons held at the trim {sank[0]:+.3f} m, "
          f"pistons out {sank[1]:+.3f} m")
    assert sank[1] < 0.0, "disarmed, it floats up"
    assert sank[1] < sank[0] - 0.01, "higher than held at the trim"
