"""`reefglider-sitl`: the simulated vehicle on a real pseudo-terminal, and the daemon on its
other end (DESIGN.md section 2).

Theory of operation. The plant plays the microcontroller: `Simulation` (sans-IO) advances it one
20 ms tick at a time and turns each tick's sensor frame into bytes for the pty; this module is
the asyncio shell that owns the clock, the pty, the daemon process and the headless ground
station.

Pacing:
- Real time (`--speedup X`): tick n starts at t0 + n * 20 ms / X on the loop's monotonic clock
  (`deadline += period`, never a sleep after the work). A tick that starts more than one period
  late is an overrun, counted; the schedule is kept, so the run catches up.
- Lockstep (`--speedup max`): tick n+1 starts as soon as the command answering the frame the
  daemon got at tick n has arrived, so the run goes as fast as the two processes can exchange
  frames, and vehicle time never depends on the wall clock. A wall-clock guard keeps a hung
  daemon from hanging the run: after LOCKSTEP_GUARD_S without the command the tick proceeds
  without it (counted, and reported at the end), and the MCU's own 500 ms watchdog, on vehicle
  time, surfaces the vehicle after 25 such ticks, as the firmware would.
  The headless ground station's requests (sitl.headless) are sent between ticks, at the
  vehicle time of the frame just answered: the next frame is held back until they are
  answered (at most GATE_LIMIT_S of wall time, below the daemon's wall-clock link watchdog),
  so each request lands between the same two frames in every run. Its HEARTBEAT, once a
  second of vehicle time, is followed by a TIMESYNC whose answer holds the frame back the same
  way. Before each tick the ground station reads everything the daemon sent while it answered
  the frame (the daemon reports a mode change or a mission item reached at once, before the
  command), so a mission's end is seen at the same tick in every run.

Start-up. The daemon is started (or, with `--no-autopilot`, awaited) and the runner waits until
it has opened the pty and, when a ground-station role is wanted, until its HEARTBEAT has been
seen. Only then is tick 0's frame sent; vehicle time starts when the daemon answers it. pyserial
flushes a port's input when it opens it, so a frame sent at that instant can be lost: tick 0's
frame is repeated every FIRST_FRAME_REPEAT_S until the first command arrives.

Stopping: at `--duration` (vehicle time), at the end of a `--mission`, on SIGINT or SIGTERM, when
the daemon exits by itself with status 0 (a ground station asked it to), or when a ground-station
request is refused. A daemon that dies after the run has started does not stop it: the plant and
the MCU run on (lockstep no longer waits) to the end of `--duration`, so the truth file shows the
MCU's watchdog surfacing the vehicle; the death is reported and the run fails. `--mcu firmware`
puts the real firmware core (sitl.firmware_mcu) in the emulator's place. The record (truth file,
figures) ends there; the daemon is sent SIGTERM and awaited. In real time the MCU goes on
ticking meanwhile, since the daemon answers a last frame with HOLD. In lockstep the run ends
with the last frame answered and no frame follows: the daemon waits its HOLD_WAIT_S (0.5 s)
for one, sends no HOLD and exits, and only then is the pty closed, so that the daemon's tick
log ends at the same tick as the truth file in every run. (Closing the pty with the SIGTERM
raced it: a daemon that saw the pty's end of file before the signal logged "MCU serial lost"
in its tick log, one run in a few dozen on a loaded machine.) Files are closed; the exit status
is 0 unless something failed.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import enum
import importlib.util
import math
import os
import signal
import sys
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.core.state import Mode
from autopilot.model.hydrostatics import FRESH_WATER_KG_M3
from autopilot.model.vehicle import VehicleModel, load_vehicle
from sitl import perturb
from sitl.companion import Companion
from sitl.faults import FaultyLine, LinkFaults
from sitl.firmware_mcu import FirmwareMcu, HeldTargets, find_or_build_binary
from sitl.fix_sources import fix_source
from sitl.gcs_client import GcsClient, GroundStation
from sitl.hardware_faults import HardwareFault, HardwareFaultPlan
from sitl.headless import ActionRefused, Gate, GcsActions, fly
from sitl.mcu_emulator import McuEmulator
from sitl.mission_end import SURFACE_STROKE_MM, MissionFollow, MissionResult
from sitl.plant import Perturbation, PlantConfig
from sitl.pty_link import PtyLink
from sitl.simulated_mcu import SimulatedMcu
from sitl.simulation import Four, McuEnd, RunFigures, Simulation
from sitl.truth import TruthWriter

TICK_S = SimulatedMcu.TICK_S
LOCKSTEP_GUARD_S = 0.5
"""Lockstep: wall-clock time to wait for a command before the tick proceeds without it (s)."""
GATE_LIMIT_S = 1.0
"""Lockstep: longest wall-clock hold of a frame for a ground-station request in flight (s);
below SITL_MCU_TIMEOUT_S, so that the daemon's wall-clock link watchdog stays quiet."""
STARTUP_TIMEOUT_S = 30.0
"""Wall-clock time the started daemon has to open the pty, send a heartbeat, answer (s)."""
SITL_MCU_TIMEOUT_S = 2.0
"""The daemon's wall-clock MCU-link timeout under SITL (the vehicle's default is 0.3 s): on a
loaded machine the simulator process can be descheduled for a few hundred ms, and that is not a
lost link. The MCU emulator's own 500 ms watchdog still runs on vehicle time."""
FIRST_FRAME_REPEAT_S = 0.5
"""Wall-clock period at which tick 0's frame is repeated until the first command (s)."""
STOP_TIMEOUT_S = 10.0
"""Wall-clock time the daemon has to exit after SIGTERM before it is killed (s)."""
GCS_HEARTBEAT_EVERY_TICKS = 50
"""The headless ground station's HEARTBEAT: once per second of vehicle time."""
DEFAULT_GCS_URL = "udpout:127.0.0.1:14550"
DEFAULT_DATA_DIR = Path("sitl-data")
DEFAULT_LOG_DIR = Path("logs")
FIX_SEED_OFFSET = 0x46495853
"""The fix source's noise stream beside --seed ("FIXS")."""
FAULT_STREAM = 0x4C494E4B  # the fault generator's stream id beside --seed ("LINK")
_PR_SET_PDEATHSIG = 1  # prctl(2) option


class DaemonChoice(enum.Enum):
    """Who answers the MCU."""

    SPAWN = enum.auto()  # the runner starts `python -m autopilot` on the pty
    BY_HAND = enum.auto()  # --no-autopilot: a daemon (or a test) opens the printed pty path
    OPEN_LOOP = enum.auto()  # --open-loop: no daemon and no pty; fixed piston targets


class McuChoice(enum.Enum):
    """What plays the microcontroller (`--mcu`)."""

    EMULATOR = "emulator"  # sitl.mcu_emulator, in this process
    FIRMWARE = "firmware"  # the firmware core built for Linux (sitl.firmware_mcu)


class StopReason(enum.Enum):
    """Why the run ended."""

    DURATION = "duration reached"
    MISSION_END = "mission complete"
    INTERRUPTED = "interrupted"
    DAEMON_STOPPED = "the daemon shut down"  # by itself with status 0 (a GCS asked it to)
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class RunnerConfig:
    """One SITL run, as the command line describes it.

    Attributes:
        speedup: real time multiplied by this (> 0), or None for lockstep (`--speedup max`).
        seed: the seed of every random number (plant noise; link faults on their own stream).
        duration_s: vehicle time to run (s), or None until interrupted (or the mission ends).
        vehicle_file: the vehicle TOML, or None for the packaged default.
        water_density_kg_m3: 997 fresh, 1025 salt, or any (kg/m^3).
        start_depth_m: starting depth (m), or None: floating at rest at the surface.
        truth_file: where to write the truth CSV, or None.
        faults: link faults on the MCU's output.
        fixes: the simulated companion's fix source (sitl.fix_sources.SOURCES: apriltag, usbl,
            none), sent to the daemon over MAVLink (sitl.companion).
        current_ned_m_s: a uniform water current in the plant, NED (m/s; `--current`, or
            `--perturb current_*_m_s`).
        hardware: hardware faults (sitl.hardware_faults): MCU reboots, stuck sensors, a jammed
            piston, a leak, a brown-out.
        daemon: who answers the MCU.
        open_loop_mm: the held piston targets (mm, FL BL BR FR) when daemon is OPEN_LOOP.
        gcs_urls: the daemon's ground-station URLs (passed through).
        data_dir: the daemon's parameter and mission directory (passed through).
        log_dir: the daemon's log directory (passed through).
        system_id: the vehicle's MAVLink system id.
        actions: what the headless ground station does.
        lockstep_guard_s: lockstep's wall-clock guard (s; not on the command line).
        perturbation: how the plant differs from the vehicle model (`--perturb`).
        mcu: what plays the microcontroller.
        daemon_options: more of the daemon's options, passed through as given
            (`--log-file-mb`, `--log-max-mb`).
    """

    speedup: float | None = 1.0
    seed: int = 0
    duration_s: float | None = None
    vehicle_file: Path | None = None
    water_density_kg_m3: float = FRESH_WATER_KG_M3
    start_depth_m: float | None = None
    truth_file: Path | None = None
    faults: LinkFaults = LinkFaults()
    hardware: tuple[HardwareFault, ...] = ()
    fixes: str = "none"
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    daemon: DaemonChoice = DaemonChoice.SPAWN
    open_loop_mm: Four | None = None
    gcs_urls: tuple[str, ...] = (DEFAULT_GCS_URL,)
    data_dir: Path = DEFAULT_DATA_DIR
    log_dir: Path = DEFAULT_LOG_DIR
    system_id: int = 1
    actions: GcsActions = GcsActions()
    lockstep_guard_s: float = LOCKSTEP_GUARD_S
    perturbation: Perturbation = Perturbation()
    mcu: McuChoice = McuChoice.EMULATOR
    daemon_options: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.speedup is not None and not (math.isfinite(self.speedup) and self.speedup > 0):
            raise ValueError(f"speedup must be a positive number or max, got {self.speedup}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ValueError(f"duration must be a positive number of seconds, got "
                             f"{self.duration_s}")
        if (self.daemon is DaemonChoice.OPEN_LOOP) != (self.open_loop_mm is not None):
            raise ValueError("open-loop piston targets go with DaemonChoice.OPEN_LOOP only")
        if self.daemon is DaemonChoice.OPEN_LOOP and (self.actions.any or self.faults.any):
            raise ValueError("--open-loop has no daemon: no ground-station actions or link "
                             "faults")

    def plant_config(self) -> PlantConfig:
        """The plant's environment and perturbation."""
        return PlantConfig(water_density_kg_m3=self.water_density_kg_m3,
                           current_ned_m_s=self.current_ned_m_s, perturbation=self.perturbation)

    @property
    def duration_ticks(self) -> int | None:
        """The duration in whole ticks (rounded), or None."""
        return None if self.duration_s is None else round(self.duration_s / TICK_S)


def daemon_argv(config: RunnerConfig, serial_path: str, extra_gcs: Sequence[str] = ()
                ) -> list[str]:
    """The daemon's command line, as `python -m autopilot` with this interpreter.

    Args:
        config: the run.
        serial_path: the pty slave's path.
        extra_gcs: more `--gcs` URLs (the headless ground station's).
    """
    argv = [sys.executable, "-m", "autopilot", "--serial", serial_path]
    for url in (*config.gcs_urls, *extra_gcs):
        argv += ["--gcs", url]
    argv += ["--data-dir", str(config.data_dir), "--log-dir", str(config.log_dir),
             "--sysid", str(config.system_id), "--mcu-timeout", f"{SITL_MCU_TIMEOUT_S:g}"]
    if config.vehicle_file is not None:
        argv += ["--vehicle", str(config.vehicle_file)]
    return [*argv, *config.daemon_options]


def daemon_environment() -> dict[str, str]:
    """This environment, with the directory holding the `autopilot` package this runner uses
    first on PYTHONPATH: the daemon is the same code as the runner's even when the project is
    not installed (run from a checkout)."""
    spec = importlib.util.find_spec("autopilot")
    environment = dict(os.environ)
    if spec is not None and spec.origin is not None:
        root = str(Path(spec.origin).resolve().parents[1])
        rest = environment.get("PYTHONPATH")
        environment["PYTHONPATH"] = root if not rest else os.pathsep.join((root, rest))
    return environment


def _die_with_parent() -> None:
    """In the daemon's process before exec (Linux): SIGTERM it when the runner dies.

    A daemon that outlived a killed runner would keep reopening its serial path, and pty paths
    are reused: it would take over the next SITL run's /dev/pts/N. (The daemon also runs in its
    own process group, so a Ctrl-C in the terminal reaches only the runner, which stops the
    daemon in order, rather than both at once.)
    """
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class _Clock:
    """Vehicle time for the headless ground station: the current tick, and waits on it."""

    def __init__(self, sim: Simulation) -> None:
        self._sim = sim
        self._waiters: list[tuple[float, asyncio.Future[None]]] = []

    @property
    def t_s(self) -> float:
        return self._sim.t_s

    def wait_until(self, t_s: float) -> Awaitable[None]:
        future: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._waiters.append((t_s, future))
        return future

    def ticked(self) -> None:
        """Resolve the waits that vehicle time has reached."""
        now = self._sim.t_s
        due = [(t, f) for t, f in self._waiters if reached(t, now)]
        self._waiters = [(t, f) for t, f in self._waiters if not reached(t, now)]
        for _, future in due:
            if not future.done():
                future.set_result(None)


def reached(t_s: float, now_s: float) -> bool:
    """Whether a wait until t_s is over at vehicle time now_s (both s; ticks are 20 ms, so
    a rounding error of a sum of ticks does not hold a wait back by one)."""
    return t_s <= now_s + 1e-9


class Runner:
    """One run: build with a config and a `say` function for the operator's lines, then
    `await run()` for the exit status."""

    def __init__(self, config: RunnerConfig, say: Callable[[str], None]) -> None:
        self._config = config
        self._say = say
        self._stopped = asyncio.Event()
        self._reason: StopReason | None = None
        self._failure: str | None = None
        self._from_daemon = asyncio.Event()
        self._gate = Gate()
        self._follow: MissionFollow | None = None
        self._mission: MissionResult | None = None
        self._floating_m = 0.0
        self._overruns = 0
        self._guard_expiries = 0
        self._gate_expiries = 0
        self._longest_gap_s = 0.0
        self._longest_gap_tick = 0
        self._ticking_s: tuple[float, float] | None = None
        self._last_text = ""
        self._pty: PtyLink | None = None
        self._gcs: GcsClient | None = None
        self._companion: Companion | None = None
        self._fix_source = fix_source(config.fixes, seed=config.seed + FIX_SEED_OFFSET)
        self._process: asyncio.subprocess.Process | None = None
        self._daemon_death: str | None = None
        self._firmware: FirmwareMcu | None = None

    # ------------------------------------------------------------------ top level

    async def run(self) -> int:
        """Run until the duration, the mission's end, a signal or a failure.

        Returns:
            The exit status: 0 after a clean stop, 1 after a failure (the reason printed).
        """
        config = self._config
        model = load_vehicle(config.vehicle_file)
        mcu = SimulatedMcu(model, config.plant_config(), seed=config.seed,
                           start_depth_m=config.start_depth_m)
        if config.actions.mission is not None:
            self._floating_m = mcu.plant.floating_depth_m((SURFACE_STROKE_MM,) * 4)
        line = FaultyLine(config.faults, np.random.Generator(
            np.random.PCG64([config.seed, FAULT_STREAM])))
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, self._stop, StopReason.INTERRUPTED, None)
        try:
            with contextlib.ExitStack() as files:
                truth = None
                if config.truth_file is not None:
                    truth = TruthWriter(files.enter_context(
                        config.truth_file.open("w", encoding="utf-8", newline="")))
                end = self._mcu_end(model)
                # Open loop bypasses the emulator; through the firmware it is the firmware's.
                hold = None if self._firmware is not None else config.open_loop_mm
                sim = Simulation(mcu, end, line, truth, hold, HardwareFaultPlan(config.hardware))
                try:
                    await self._run(sim)
                finally:
                    await self._shut_down()
                if self._daemon_death is not None:
                    self._fail_late(self._daemon_death)
                self._report(sim)
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
        return 1 if self._reason is StopReason.FAILED else 0

    def _mcu_end(self, model: VehicleModel) -> McuEnd:
        """The emulator, or the host firmware started on its own pty (--mcu firmware); in open
        loop, the firmware answered with the held targets at every tick."""
        config = self._config
        if config.mcu is McuChoice.EMULATOR:
            return McuEmulator(system_id=config.system_id)
        firmware = FirmwareMcu(find_or_build_binary(), model, system_id=config.system_id)
        self._firmware = firmware
        if config.open_loop_mm is not None:
            return HeldTargets(firmware, config.open_loop_mm, system_id=config.system_id)

        def reported() -> None:
            firmware.poll_reports()
            self._from_daemon.set()

        asyncio.get_running_loop().add_reader(firmware.fileno(), reported)
        return firmware

    def _stop(self, reason: StopReason, failure: str | None) -> None:
        if self._reason is None:
            self._reason, self._failure = reason, failure
            self._stopped.set()

    async def _run(self, sim: Simulation) -> None:
        config = self._config
        extra_gcs: list[str] = []
        if config.daemon is not DaemonChoice.OPEN_LOOP:
            self._pty = PtyLink.open()
            if config.actions.any:
                self._gcs = GcsClient(config.system_id, self._vehicle_text)
                extra_gcs.append(f"udpout:127.0.0.1:{await self._gcs.open()}")
            if self._fix_source is not None:
                self._companion = Companion(config.system_id, config.fixes)
                extra_gcs.append(f"udpout:127.0.0.1:{await self._companion.open()}")
        self._banner(extra_gcs)
        if config.daemon is DaemonChoice.SPAWN:
            assert self._pty is not None
            self._process = await asyncio.create_subprocess_exec(
                *daemon_argv(config, self._pty.path, extra_gcs), env=daemon_environment(),
                preexec_fn=_die_with_parent, process_group=0)
            self._say(f"  autopilot daemon started: pid {self._process.pid}")
        async with asyncio.TaskGroup() as tasks:
            work = [tasks.create_task(self._drive(sim))]
            if self._process is not None:
                work.append(tasks.create_task(self._watch_daemon(self._process, sim)))
            await self._stopped.wait()
            sim.stop_recording()
            lockstep_end = config.speedup is None and self._pty is not None
            if self._process is not None:
                await self._stop_daemon(self._process)
            elif lockstep_end and self._pty is not None:
                self._pty.close()
            for task in work:
                task.cancel()

    async def _drive(self, sim: Simulation) -> None:
        """Start-up, then the ticks and the ground station's script side by side."""
        if self._pty is not None and not await self._start(sim):
            return
        async with asyncio.TaskGroup() as tasks:
            clock = _Clock(sim)
            tasks.create_task(self._ticks(sim, clock))
            if self._gcs is not None:
                tasks.create_task(self._ground_station(self._gcs, clock))

    # ------------------------------------------------------------------ start-up

    async def _start(self, sim: Simulation) -> bool:
        """Wait for the daemon to open the pty (and say hello), send tick 0, get its answer."""
        pty = self._pty
        assert pty is not None
        sim.warm_up()
        limit = STARTUP_TIMEOUT_S if self._config.daemon is DaemonChoice.SPAWN else None
        if not await pty.wait_for_peer(limit):
            self._stop(StopReason.FAILED, f"the daemon did not open {pty.path} within {limit:g} s")
            return False
        if self._gcs is not None:
            try:
                await asyncio.wait_for(self._gcs.heartbeat_seen.wait(), limit)
            except TimeoutError:
                self._stop(StopReason.FAILED, f"no HEARTBEAT from the daemon within {limit:g} s")
                return False
        self._read_serial(sim)
        pty.write(sim.transmit())
        loop = asyncio.get_running_loop()
        give_up = None if limit is None else loop.time() + limit
        while not await self._until(lambda: sim.emulator.last_command() is not None,
                                    FIRST_FRAME_REPEAT_S):
            if give_up is not None and loop.time() >= give_up:
                self._stop(StopReason.FAILED, f"the daemon did not answer within {limit:g} s")
                return False
            pty.write(sim.retransmit_first_frame())
        return True

    def _read_serial(self, sim: Simulation) -> None:
        """Hand the daemon's bytes to the simulation from now on."""
        pty = self._pty
        assert pty is not None

        def received(data: bytes) -> None:
            sim.receive(data)
            self._from_daemon.set()

        def closed() -> None:
            self._from_daemon.set()
            if self._reason is None:
                self._say(f"sitl: {pty.path} was closed by the daemon; the MCU goes on ticking")

        pty.start_reading(received, closed)

    async def _until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        """Wait until condition holds, re-checking it whenever the daemon sends bytes.

        Returns:
            Whether it holds (False after timeout_s of wall-clock time).
        """
        if condition():
            return True
        try:
            async with asyncio.timeout(timeout_s):
                while not condition():
                    self._from_daemon.clear()
                    await self._from_daemon.wait()
        except TimeoutError:
            return condition()
        return True

    # ------------------------------------------------------------------ ticks

    async def _ticks(self, sim: Simulation, clock: _Clock) -> None:
        loop = asyncio.get_running_loop()
        started_s = loop.time()
        try:
            await self._tick_loop(sim, clock)
        finally:
            self._ticking_s = (started_s, loop.time())

    async def _tick_loop(self, sim: Simulation, clock: _Clock) -> None:
        config = self._config
        loop = asyncio.get_running_loop()
        last_tick = config.duration_ticks
        lockstep = config.speedup is None
        period_s = None if config.speedup is None else TICK_S / config.speedup
        deadline = last_sent_at = loop.time()
        gcs = self._gcs
        while True:
            if period_s is None:
                await self._lockstep_wait(sim)
            else:
                deadline += period_s
                await asyncio.sleep(deadline - loop.time())
                if loop.time() - deadline > period_s:
                    self._overruns += 1
            if gcs is not None:
                gcs.drain()  # what the daemon said while it answered this tick's frame
                self._watch_mission(sim)
            if sim.tick == last_tick:  # its frame answered (lockstep) or its 20 ms over
                self._stop(StopReason.DURATION, None)
            if self._ended(sim):
                return
            clock.ticked()
            # A dead daemon answers nothing: the plant and the MCU run on without holding a
            # frame for an answer (each would wait out GATE_LIMIT_S of wall-clock time).
            holds = lockstep and self._daemon_death is None
            # The fixes measured at this tick go out now, the frame answered, and in lockstep
            # the next frame waits for the daemon's answer to the companion's TIMESYNC after
            # them: they join the same tick in every run (and in process).
            if self._send_fixes(sim) and holds and self._companion is not None \
                    and not await self._companion.synchronise(GATE_LIMIT_S):
                self._gate_expiries += 1
            if gcs is not None and holds:
                await self._hold_for_ground_station()
            if gcs is not None and (sim.tick + 1) % GCS_HEARTBEAT_EVERY_TICKS == 0:
                gcs.send_heartbeat()
                if holds and not await gcs.synchronise(GATE_LIMIT_S):
                    self._gate_expiries += 1
            if self._ended(sim):  # a request was refused meanwhile
                return
            if self._pty is None and self._firmware is not None:
                sim.transmit()  # open loop through the firmware: its tick, and the held command
            sim.advance()
            if self._pty is not None:
                if period_s is not None and self._pty.peer_closed.is_set() \
                        and self._pty.peer_present():
                    self._say(f"sitl: {self._pty.path} opened again")
                    self._read_serial(sim)
                self._pty.write(sim.transmit())
                sent_at = loop.time()
                if sent_at - last_sent_at > self._longest_gap_s:
                    self._longest_gap_s, self._longest_gap_tick = sent_at - last_sent_at, sim.tick
                last_sent_at = sent_at

    def _send_fixes(self, sim: Simulation) -> bool:
        """The companion's fixes due at this tick, measured on the plant's truth; True when
        any was sent."""
        if self._fix_source is None or self._companion is None:
            return False
        state = sim.mcu.state
        sent = False
        for fix in self._fix_source.sample(sim.t_s, state.eta[0], state.eta[1], state.eta[2]):
            sent |= self._companion.send(fix)
        return sent

    def _ended(self, sim: Simulation) -> bool:
        """Once stopped, the record ends at this tick; True when the ticks end too (lockstep,
        or no daemon to answer a last frame with HOLD)."""
        if not self._stopped.is_set():
            return False
        sim.stop_recording()
        return self._config.speedup is None or self._process is None

    def _watch_mission(self, sim: Simulation) -> None:
        """End the run when the followed mission and its end action have ended (judged at
        this tick)."""
        if self._follow is None:
            return
        end = self._follow.check(sim.t_s, sim.mcu.state)
        if end is None:
            return
        self._follow = None
        self._mission = end
        if end.failure is None:
            self._stop(StopReason.MISSION_END, None)
        else:
            self._stop(StopReason.FAILED, end.failure)

    async def _lockstep_wait(self, sim: Simulation) -> None:
        """Wait for the command answering this tick's frame (with the guard)."""
        pty = self._pty
        if pty is None or sim.command_in() or self._daemon_death is not None:
            await asyncio.sleep(0)  # nothing to wait for: still let signals and timers in
            if pty is None or self._daemon_death is not None:
                return
        if pty.peer_closed.is_set() and self._config.daemon is DaemonChoice.BY_HAND:
            self._say(f"sitl: lockstep waits for {pty.path} to be opened again")
            await pty.wait_for_peer()
            self._say(f"sitl: {pty.path} opened again")
            self._read_serial(sim)
        if not await self._until(sim.command_in, self._config.lockstep_guard_s):
            self._guard_expiries += 1

    async def _hold_for_ground_station(self) -> None:
        """Lockstep, before the next frame goes out: let the ground station send what is due
        at this tick, and hold the frame back (at most GATE_LIMIT_S) until its requests are
        answered. The daemon, which has answered the previous frame, then handles each request
        alone, so it takes effect from the next frame in every run."""
        await asyncio.sleep(0)
        try:
            async with asyncio.timeout(GATE_LIMIT_S):
                while self._gate.closed:  # re-checked: one answer may lead to the next request
                    await self._gate.wait_open()
        except TimeoutError:
            self._gate_expiries += 1

    # ------------------------------------------------------------------ ground station

    async def _ground_station(self, gcs: GcsClient, clock: _Clock) -> None:
        actions = self._config.actions
        try:
            await fly(gcs, actions, clock, self._gate, self._say)
        except ActionRefused as exc:
            self._stop(StopReason.FAILED, str(exc))
            return
        if actions.mission is not None:
            self._follow = MissionFollow(gcs, self._floating_m)

    def _vehicle_text(self, severity: int, text: str) -> None:
        if text != self._last_text:
            self._say(f"vehicle: {text}")
        self._last_text = text

    # ------------------------------------------------------------------ the daemon

    async def _watch_daemon(self, process: asyncio.subprocess.Process, sim: Simulation) -> None:
        """A daemon that exits by itself: status 0 (a ground station asked) ends the run;
        otherwise it died, and once the run has started the plant and the MCU go on to the
        end of --duration, so that the truth shows what the vehicle does then (the MCU's
        watchdog surfaces it). The run fails either way."""
        status = await process.wait()
        if status == 0:
            self._stop(StopReason.DAEMON_STOPPED, None)
            return
        death = f"the autopilot daemon exited by itself with status {status}"
        if sim.emulator.last_command() is None or self._config.duration_s is None:
            self._stop(StopReason.FAILED, death)
            return
        self._daemon_death = death
        self._from_daemon.set()
        self._say(f"sitl: {death} at t={sim.t_s:.2f} s; the plant and the MCU run on to "
                  f"t={self._config.duration_s:g} s")

    async def _stop_daemon(self, process: asyncio.subprocess.Process) -> None:
        """SIGTERM, then wait for the exit with the pty open, while the ticks go on in real
        time (the daemon answers a last frame with HOLD before it exits) or not at all in
        lockstep (no frame follows the last one answered: the daemon's wait for one ends);
        kill it after STOP_TIMEOUT_S."""
        if process.returncode is not None:
            return
        process.send_signal(signal.SIGTERM)
        try:
            status = await asyncio.wait_for(process.wait(), STOP_TIMEOUT_S)
        except TimeoutError:
            process.kill()
            await process.wait()
            self._fail_late(f"the daemon did not stop within {STOP_TIMEOUT_S:g} s of SIGTERM "
                            "and was killed")
            return
        if status != 0:
            self._fail_late(f"the daemon exited with status {status} after SIGTERM")

    async def _shut_down(self) -> None:
        """Whatever happened: no daemon left behind, sockets and the pty closed."""
        process = self._process
        if process is not None and process.returncode is None:
            process.kill()
            await process.wait()
        if self._gcs is not None:
            self._gcs.close()
        if self._companion is not None:
            self._companion.close()
        if self._pty is not None:
            self._pty.close()
        if self._firmware is not None:
            asyncio.get_running_loop().remove_reader(self._firmware.fileno())
            self._firmware.close()

    def _fail_late(self, failure: str) -> None:
        """A failure found while stopping overrides a clean stop reason."""
        if self._reason is not StopReason.FAILED:
            self._reason, self._failure = StopReason.FAILED, failure

    # ------------------------------------------------------------------ output

    def _banner(self, extra_gcs: Sequence[str]) -> None:
        config = self._config
        pace = "lockstep (--speedup max)" if config.speedup is None else (
            f"real time x{config.speedup:g}")
        vehicle = config.vehicle_file or "packaged default"
        start = ("floating at the surface" if config.start_depth_m is None
                 else f"at {config.start_depth_m:g} m")
        say = self._say
        say(f"ReefGlider SITL: {pace}, seed {config.seed}, vehicle {vehicle}, water "
            f"{config.water_density_kg_m3:g} kg/m^3, starting {start}")
        perturbed = perturbation_text(config)
        if perturbed:
            say(f"  plant perturbed: {perturbed}")
        if config.daemon is DaemonChoice.OPEN_LOOP:
            assert config.open_loop_mm is not None
            say("  open loop, no daemon: pistons held at "
                + ",".join(f"{t:g}" for t in config.open_loop_mm) + " mm (FL,BL,BR,FR)")
            if self._firmware is not None:
                say(f"  MCU: the host firmware (firmware/), pid {self._firmware.pid}, given "
                    "those targets as the command for every frame")
        else:
            assert self._pty is not None
            say(f"  MCU serial (pty): {self._pty.path}")
            if self._firmware is not None:
                say(f"  MCU: the host firmware (firmware/), pid {self._firmware.pid}, on its own "
                    f"serial {self._firmware.serial_path}")
            for url in config.gcs_urls:
                say(f"  ground stations: {url}" + (
                    "  (QGroundControl on this machine connects by itself; "
                    "MAVProxy: mavproxy.py --master udpin:127.0.0.1:14550)"
                    if url == DEFAULT_GCS_URL else ""))
            say(f"  parameters and mission: {config.data_dir.resolve()}")
            say(f"  logs: {config.log_dir.resolve()}")
            if config.daemon is DaemonChoice.BY_HAND:
                say("  waiting for a daemon on the pty; start one with:")
                say("    " + " ".join(daemon_argv(config, self._pty.path, extra_gcs)))
        for fault in config.hardware:
            until = "" if fault.end_s is None else f" until {fault.end_s:g} s"
            say(f"  hardware fault: {fault.kind.value} at {fault.start_s:g} s{until}")
        if config.truth_file is not None:
            say(f"  truth: {config.truth_file}")
        say("  Ctrl-C stops." if config.duration_s is None
            else f"  runs {config.duration_s:g} s of vehicle time; Ctrl-C stops sooner.")

    def _report(self, sim: Simulation) -> None:
        config = self._config
        reason = self._reason or StopReason.INTERRUPTED
        dropped = None if self._pty is None else self._pty.bytes_dropped
        mission = self._mission or (None if self._follow is None
                                    else MissionResult(None, self._follow.completed_s))
        for text in report_lines(config, sim, reason, self._gcs, dropped, mission):
            self._say(text)
        if config.speedup is None and self._ticking_s is not None:
            wall_s = self._ticking_s[1] - self._ticking_s[0]
            ticks = sim.figures().ticks
            self._say(f"lockstep: {ticks} ticks in {wall_s:.2f} s wall, "
                      f"{ticks * TICK_S / max(wall_s, 1e-9):.1f} x real time")
        if config.speedup is None and self._pty is not None:
            self._say(f"lockstep: guard expired {self._guard_expiries} times, "
                      f"{self._gate_expiries} ground-station exchanges held a frame longer "
                      f"than {GATE_LIMIT_S:g} s, longest wall-clock gap between frames "
                      f"{self._longest_gap_s * 1e3:.0f} ms (before tick {self._longest_gap_tick})")
        elif config.speedup is not None:
            self._say(f"real time x{config.speedup:g}: {self._overruns} overruns")
        if self._failure is not None:
            self._say(f"sitl: FAILED: {self._failure}")


def perturbation_text(config: RunnerConfig) -> str:
    """How the run's plant differs from the model, as `--perturb` writes it ("" if not)."""
    base = PlantConfig(water_density_kg_m3=config.water_density_kg_m3)
    return perturb.format_values(perturb.values_of(config.plant_config(), base))


def energy_line(figures: RunFigures) -> str:
    """The pistons' energy over the run, from the plant's truth (the P16 current model of the
    vehicle file's [actuator], autopilot.model.piston_power), and per hour of it."""
    hours = figures.t_s / 3600.0
    per_hour = figures.piston_energy_j / hours if hours > 0.0 else 0.0
    return (f"pistons: {figures.piston_energy_j:.1f} J ({figures.piston_energy_j / 3.6:.2f} mWh) "
            f"over the run, {per_hour:.0f} J per hour of it")


def report_lines(config: RunnerConfig, sim: Simulation, reason: StopReason,
                 gcs: GroundStation | None, pty_bytes_dropped: int | None = None,
                 mission: MissionResult | None = None) -> list[str]:
    """The end-of-run summary of both runners (pty and in-process): the stop and the truth's
    figures, the mission (its items, when the last was reached, what the end action did), the
    vehicle's last HEARTBEAT, the link's counters (with the bytes the pty did not take, when
    there is one)."""
    figures = sim.figures()
    depth = (f"max depth {figures.max_depth_m:.3f} m ("
             f"{figures.max_depth_m - figures.start_depth_m:.3f} m below the start, "
             f"the autopilot's zero)")
    lines = [f"sitl: {reason.value} at t={figures.t_s:.2f} s ({figures.ticks} ticks); {depth}, "
             f"piston travel {figures.piston_travel_mm:.1f} mm",
             energy_line(figures)]
    if config.actions.mission is not None and gcs is not None:
        total = len(config.actions.mission)
        completed = len(set(gcs.items_reached))
        completed_s = figures.t_s if mission is None or mission.completed_s is None \
            else mission.completed_s
        lines.append(f"mission: {completed} of {total} items completed in {completed_s:.2f} s, "
                     f"{depth}, piston travel {figures.piston_travel_mm:.1f} mm")
        if mission is not None and mission.completed_s is not None:
            action = mission.end_action or (
                "not finished" if mission.failure is None else "failed")
            lines.append(f"end action: {action}")
    heartbeat = None if gcs is None else gcs.heartbeat
    if heartbeat is not None:
        mode = next((m.name for m in Mode if m == heartbeat.custom_mode),
                    f"mode {heartbeat.custom_mode}")
        armed = "armed" if heartbeat.armed else "disarmed"
        lines.append(f"vehicle: last heartbeat {mode}, {armed}")
    if config.daemon is not DaemonChoice.OPEN_LOOP:
        counts = sim.line.counts
        stats = sim.emulator.stats
        pty = "" if pty_bytes_dropped is None else (
            f", {pty_bytes_dropped} bytes not taken by the pty")
        lines.append(f"link: {stats.frames_sent} frames sent, {counts.dropped} dropped, "
                     f"{counts.garbage_bytes} garbage bytes injected{pty}; MCU accepted "
                     f"{stats.frames_received} commands, refused {stats.frames_rejected}, "
                     f"{stats.garbage_bytes} garbage bytes, watchdog trips {stats.timeouts}, "
                     f"MCU reboots {sim.mcu_reboots}")
    return lines


async def run(config: RunnerConfig, say: Callable[[str], None]) -> int:
    """Run one SITL session.

    Args:
        config: the run.
        say: prints one line for the operator.

    Returns:
        The exit status (0 clean, 1 failed).

    Raises:
        VehicleFileError: the vehicle file cannot be used.
        OSError: the truth file cannot be written, or no pty is free.
    """
    return await Runner(config, say).run()
