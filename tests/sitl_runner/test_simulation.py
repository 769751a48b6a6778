"""The runner's sans-IO tick engine: what it waits for, what the MCU applies, and the watchdog
taking over when commands stop (what happens in lockstep after the guard)."""

from __future__ import annotations

import io

import numpy as np

from autopilot.link_contract import CommandFlags, PistonCommand
from autopilot.model.vehicle import load_vehicle
from autopilot.protocol.mcu_link import McuLink, SensorFrameReceived
from sitl.faults import FaultyLine, LinkFaults
from sitl.mcu_emulator import McuEmulator
from sitl.plant import PlantConfig
from sitl.simulated_mcu import SimulatedMcu
from sitl.simulation import Simulation
from sitl.truth import TruthWriter

TARGETS_MM = (40.0, 40.0, 40.0, 40.0)
NO_FAULTS = LinkFaults()


def _simulation(faults: LinkFaults = NO_FAULTS, truth: TruthWriter | None = None
                ) -> Simulation:
    mcu = SimulatedMcu(load_vehicle(), PlantConfig(), seed=1, start_depth_m=1.0)
    line = FaultyLine(faults, np.random.Generator(np.random.PCG64(2)))
    return Simulation(mcu, McuEmulator(), line, truth)


def _answer(link: McuLink, data: bytes, now: float) -> bytes:
    link.receive_data(data, now)
    for event in link.events_received():
        if isinstance(event, SensorFrameReceived):
            link.send_command(PistonCommand(event.frame.tick, TARGETS_MM, CommandFlags.ARMED))
    return link.data_to_send()


def test_waits_for_the_answer_to_the_frame_delivered_and_obeys_it() -> None:
    sim = _simulation()
    link = McuLink(timeout_s=10.0)
    data = sim.transmit()
    assert sim.awaiting == 0 and not sim.command_in()
    sim.receive(_answer(link, data, 0.0))
    assert sim.command_in() and sim.awaiting is None
    for tick in range(1, 200):
        sim.advance()
        data = sim.transmit()
        assert sim.awaiting == tick
        sim.receive(_answer(link, data, tick * 0.02))
    # 10 mm at 2.5 to 4.8 mm/s takes 2 to 4 s: after 4 s every rod is at 40 mm (within the
    # 0.3 mm backlash).
    np.testing.assert_allclose(sim.mcu.state.piston_positions_mm, TARGETS_MM, atol=0.3)
    assert not sim.emulator.watchdog_active


def test_watchdog_surfaces_25_ticks_after_the_last_command() -> None:
    sim = _simulation()
    link = McuLink(timeout_s=10.0)
    sim.receive(_answer(link, sim.transmit(), 0.0))
    for tick in range(1, 50):
        sim.advance()
        sim.receive(_answer(link, sim.transmit(), tick * 0.02))
    fl_before = sim.mcu.state.piston_positions_mm[0]
    quiet_ticks = 0
    while not sim.emulator.watchdog_active:  # no more answers: the lockstep guard's case
        sim.advance()
        sim.transmit()
        quiet_ticks += 1
    # The last command came at tick 49 (t = 0.98 s); the watchdog trips at 0.98 + 0.5 s.
    assert quiet_ticks == 25
    assert sim.mcu.state.piston_positions_mm[0] < fl_before  # still obeying 40 mm until then
    for _ in range(50):
        sim.advance()
        sim.transmit()
    assert sim.mcu.state.piston_positions_mm[0] > fl_before  # now driven out, towards 100 mm
    assert sim.emulator.stats.timeouts == 1


def test_a_dropped_frame_is_not_waited_for_and_records_stop_at_stop_recording() -> None:
    stream = io.StringIO()
    sim = _simulation(LinkFaults(drop_probability=1.0), TruthWriter(stream))
    assert sim.transmit() == b""
    assert sim.command_in() and sim.awaiting is None
    for _ in range(10):
        sim.advance()
    sim.stop_recording()
    frozen = sim.figures()
    for _ in range(10):
        sim.advance()
    assert sim.figures() == frozen
    assert frozen.ticks == 10 and abs(frozen.t_s - 0.2) < 1e-12
    assert len(stream.getvalue().splitlines()) == 1 + 11  # header, ticks 0..10
