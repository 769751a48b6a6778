"""One SITL run's vehicle side, sans-IO: the simulated MCU, its end of the link, the faulty wire
and the truth file, advanced one 20 ms tick at a time on vehicle time.

The runner (sitl.runner) owns the clock and the pty; this object owns what happens at a tick:

    sim = Simulation(mcu, emulator, line, truth)
    write(sim.transmit())          # tick 0's sensor frame (through the faults) to the daemon
    sim.receive(data)              # command bytes read from the pty, stamped with vehicle time
    if sim.command_in(): ...       # lockstep: the command answering the delivered frame came
    sim.advance()                  # the MCU applies what is in force, the plant moves 20 ms
    write(sim.transmit())          # the next tick's frame

The MCU applies, at the start of tick n+1, the command in force at that instant under the
firmware's rules (`McuEmulator.effective_targets`): the last valid command, or every piston
out once no valid command came for 500 ms of vehicle time. In open loop (`hold_mm`) there is
no emulator in the loop: the pistons are driven to the held targets, armed.

Hardware faults (`sitl.hardware_faults`) act here too: a frame is changed by the plan before it
is encoded (stuck sensors, leak, brown-out), a jammed piston's target is replaced by where it
jammed, and an MCU reboot restarts the wire's tick and MCU time at 0 and the emulator's watchdog
in its boot state. Vehicle time (`t_s`, the plant's) keeps counting across a reboot; `wire_tick`
is the tick the MCU sends.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

from autopilot.link_contract import CommandFlags, PistonCommand, SensorFrame
from autopilot.protocol.mcu_link import LinkStats
from sitl.faults import FaultyLine
from sitl.hardware_faults import HardwareFaultPlan
from sitl.simulated_mcu import SimulatedMcu
from sitl.truth import TruthWriter

Four = tuple[float, float, float, float]


class McuEnd(Protocol):
    """The MCU's end of the link as the simulation drives it: sitl.mcu_emulator.McuEmulator,
    or the real firmware in its own process (sitl.firmware_mcu.FirmwareMcu)."""

    @property
    def stats(self) -> LinkStats: ...

    def send_sensor_frame(self, frame: SensorFrame) -> None: ...

    def data_to_send(self) -> bytes: ...

    def receive_data(self, data: bytes, now: float) -> None: ...

    def effective_targets(
        self, now: float
    ) -> tuple[tuple[float, float, float, float], CommandFlags, bool]: ...

    def last_command(self) -> PistonCommand | None: ...

    def reboot(self) -> None: ...


@dataclass(frozen=True, slots=True)
class RunFigures:
    """What a run did, from the plant's truth.

    Attributes:
        t_s: vehicle time reached (s).
        ticks: ticks advanced.
        max_depth_m: deepest depth of the body origin below the still water line (m).
        start_depth_m: depth of the body origin at tick 0 (m): floating, the vehicle's draft.
            The autopilot measures depth from the pressure at boot, so its depth is
            max_depth_m - start_depth_m for a run that boots floating.
        piston_travel_mm: total motor travel of the four pistons (mm).
        piston_energy_j: total electrical energy the four pistons drew (J).
    """

    t_s: float
    ticks: int
    max_depth_m: float
    start_depth_m: float
    piston_travel_mm: float
    piston_energy_j: float


class Simulation:
    """The vehicle side of a run.

    Args:
        mcu: the plant and sensors, at tick 0.
        emulator: the MCU's end of the link (frames out, commands in, watchdog): the emulator
            or the host firmware.
        line: the MCU-to-daemon wire with its faults.
        truth: where to write the truth rows, or None.
        hold_mm: open loop: hold these targets (mm, FL BL BR FR) instead of obeying commands.
        hardware: hardware faults to inject (none by default).
    """

    def __init__(self, mcu: SimulatedMcu, emulator: McuEnd, line: FaultyLine,
                 truth: TruthWriter | None = None, hold_mm: Four | None = None,
                 hardware: HardwareFaultPlan | None = None) -> None:
        self._mcu = mcu
        self._emulator = emulator
        self._line = line
        self._hardware = HardwareFaultPlan() if hardware is None else hardware
        self._tick_offset = 0
        self.mcu_reboots = 0
        self._truth = truth
        self._hold_mm = hold_mm
        self._awaiting: int | None = None
        self._start_depth_m = mcu.state.depth_m
        self._max_depth_m = mcu.state.depth_m
        self._final: RunFigures | None = None
        if truth is not None:
            truth.write(mcu.state)

    @property
    def mcu(self) -> SimulatedMcu:
        """The simulated MCU (plant, pistons, sensors)."""
        return self._mcu

    @property
    def emulator(self) -> McuEnd:
        """The MCU's end of the link."""
        return self._emulator

    @property
    def line(self) -> FaultyLine:
        """The faulty wire (its counts)."""
        return self._line

    @property
    def tick(self) -> int:
        """The current tick."""
        return self._mcu.tick

    @property
    def wire_tick(self) -> int:
        """The tick the MCU puts in this tick's frame (0 again after an MCU reboot)."""
        return self._mcu.tick - self._tick_offset

    @property
    def t_s(self) -> float:
        """Vehicle time of the current tick (s)."""
        return self._mcu.tick * SimulatedMcu.TICK_S

    @property
    def awaiting(self) -> int | None:
        """The tick of the frame the daemon received at this tick and has yet to answer, or None
        (nothing was delivered at this tick, or its answer came)."""
        return None if self.command_in() else self._awaiting

    def warm_up(self) -> None:
        """Step the plant once and throw the result away (the plant is pure, so nothing
        changes): one-time costs such as numba's compilation of the dynamics are paid now,
        before the daemon's wall-clock link watchdog is running, not between ticks 0 and 1."""
        state = self._mcu.state
        self._mcu.plant.step(state, state.piston_positions_mm, False, SimulatedMcu.TICK_S)

    def _frame(self) -> SensorFrame:
        """This tick's frame as the MCU sends it: faults applied, tick and time since its boot."""
        frame = self._hardware.sensor_frame(self._mcu.sensor_frame(), self.t_s)
        if not self._tick_offset:
            return frame
        boot_us = round(self._tick_offset * SimulatedMcu.TICK_S * 1e6)
        return replace(frame, tick=frame.tick - self._tick_offset,
                       mcu_time_us=frame.mcu_time_us - boot_us)

    def transmit(self) -> bytes:
        """Encode this tick's sensor frame; return the bytes that reach the daemon now."""
        self._emulator.send_sensor_frame(self._frame())
        delivery = self._line.carry(self._emulator.data_to_send(), self.tick)
        sent = delivery.frame_tick
        self._awaiting = None if sent is None or sent < self._tick_offset else (
            sent - self._tick_offset)
        return delivery.data

    def retransmit_first_frame(self) -> bytes:
        """Tick 0's frame again, past the faults (the start-up repeat; see sitl.runner)."""
        self._emulator.send_sensor_frame(self._frame())
        return self._emulator.data_to_send()

    def receive(self, data: bytes) -> None:
        """Command bytes from the daemon, received during the current tick."""
        self._emulator.receive_data(data, self.t_s)

    def command_in(self) -> bool:
        """True when the frame delivered at this tick has been answered (or none was)."""
        if self._awaiting is None:
            return True
        last = self._emulator.last_command()
        return last is not None and last.tick >= self._awaiting

    def advance(self) -> None:
        """Apply the command in force (or the held targets), move the plant one tick, and write
        its truth row (until `stop_recording`)."""
        t_next_s = (self.tick + 1) * SimulatedMcu.TICK_S
        if self._hold_mm is not None:
            targets: Four = self._hold_mm
            flags = CommandFlags.ARMED
        else:
            targets, flags, _ = self._emulator.effective_targets(t_next_s)
        motor_mm = [p.motor_mm for p in self._mcu.state.pistons]
        targets = self._hardware.piston_targets(targets, motor_mm, t_next_s)
        self._mcu.apply(targets, flags)
        self._mcu.advance()
        if self._hardware.reboot_due(self.t_s):
            self._tick_offset = self._mcu.tick
            self._emulator.reboot()
            self.mcu_reboots += 1
        if self._final is not None:
            return
        state = self._mcu.state
        self._max_depth_m = max(self._max_depth_m, state.depth_m)
        if self._truth is not None:
            self._truth.write(state)

    def stop_recording(self) -> None:
        """End the run's record here: no more truth rows, and `figures` stays as it is now.
        The plant still advances (the MCU keeps ticking while the daemon shuts down)."""
        if self._final is None:
            self._final = self.figures()

    def figures(self) -> RunFigures:
        """The run up to now, or up to `stop_recording`, from the truth."""
        if self._final is not None:
            return self._final
        pistons = self._mcu.state.pistons
        return RunFigures(
            t_s=self.t_s,
            ticks=self.tick,
            max_depth_m=self._max_depth_m,
            start_depth_m=self._start_depth_m,
            piston_travel_mm=sum(p.travel_mm for p in pistons),
            piston_energy_j=sum(p.energy_j for p in pistons),
        )
