"""`reefglider-sitl --in-process`: the lockstep in one process, with no pty, socket or event loop.

The same sans-IO objects as a pty run, wired by a plain loop (DESIGN.md section 10):

    plant + sensors (SimulatedMcu) -> MCU emulator -> faulty line -> bytes -> McuLink -> core
        ^                                                                          |
        +---------------- MCU emulator <- bytes <- McuLink <- PistonCommand <------+
    headless ground station (InProcessGcs) <- MAVLink bytes -> GcsEndpoint -> core

The core is built as the daemon builds it (`load_core`: the parameters and the stored mission of
`--data-dir`, read and never written back), the frames and commands go through the MAVLink
encoding both ends use on the wire, and the ground station's script is the pty run's own
(`sitl.headless.fly`, its requests answered before they return). The loop does, per tick, what
the pty lockstep and the daemon do, in the same order:

1. the frame of tick n (through the line's faults) to McuLink; the core's tick on each sensor
   frame, the endpoint polled at once when the tick changed the mode, the armed state or the
   current item (as the daemon does), the command back to the emulator, the record to the
   tick log;
2. the ground station reads what the endpoint sent, the mission watch judges, the duration
   is checked; the record ends at tick n when the run stops;
3. the script's waits due at t_n are resumed (its requests answered by the endpoint), then
   the ground station's HEARTBEAT at every 50th tick;
4. the plant advances to tick n+1 under the command the emulator has in force.

So a run writes, for the same seed and options, the truth file and the tick log of the pty
lockstep, byte for byte (tests/sitl_runner/test_inprocess.py), at the cost of one Python
process and no context switch per tick. What a pty run has and this has not: other ground
stations (`--gcs`), a daemon started by hand, the `.tlog` and the PM records.
"""

from __future__ import annotations

import difflib
import gc
import time
from collections.abc import Callable, Coroutine, Generator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.params import ParamStore, ParamType, default_param_specs
from autopilot.errors import ParamError
from autopilot.model.vehicle import load_vehicle
from autopilot.protocol.gcs_endpoint import GcsEndpoint, VehicleIdentity
from autopilot.protocol.mcu_link import (
    AUTOPILOT_COMPONENT_ID,
    LinkRestored,
    McuLink,
    SensorFrameReceived,
)
from autopilot.runtime.daemon import load_core, software_version
from autopilot.runtime.dataflash import Build, TickLayout, record_columns
from autopilot.runtime.logs import BINLOG_NAME, BinLog, make_run_dir
from autopilot.runtime.storage import DataStore
from gcs_scripts.link import enum_name
from gcs_scripts.mission_files import Item
from sitl.companion import companion_codec, fix_message
from sitl.faults import FaultyLine
from sitl.fix_sources import FixSource, fix_source
from sitl.gcs_client import GcsTimeout, GroundStation, ParamAnswer
from sitl.hardware_faults import HardwareFaultPlan
from sitl.headless import ActionRefused, Gate, fly
from sitl.mcu_emulator import McuEmulator
from sitl.mission_end import SURFACE_STROKE_MM, MissionFollow, MissionResult
from sitl.plant import PlantState
from sitl.runner import (
    FAULT_STREAM,
    FIX_SEED_OFFSET,
    GCS_HEARTBEAT_EVERY_TICKS,
    SITL_MCU_TIMEOUT_S,
    TICK_S,
    DaemonChoice,
    McuChoice,
    RunnerConfig,
    StopReason,
    perturbation_text,
    reached,
    report_lines,
)
from sitl.simulated_mcu import SimulatedMcu
from sitl.simulation import Simulation
from sitl.truth import TruthWriter

GCS_CHANNEL = "headless"
"""The in-process ground station's channel name at the endpoint."""

COMPANION_CHANNEL = "companion"
"""The in-process companion's (`--fixes`) channel name at the endpoint."""

WALL_CHECK_EVERY_TICKS = 50
"""How often the wall-clock limit is checked (ticks)."""

TickObserver = Callable[[TickRecord, PlantState], None]
"""Called once per recorded tick with the core's record and the plant's state after it."""


class RunTimeout(TimeoutError):
    """The run took longer than its wall-clock limit."""


class InProcessGcs(GroundStation):
    """The headless ground station wired straight to a `GcsEndpoint` on one channel.

    Frames go to the endpoint as bytes and its answers come back as bytes, so every request
    takes the same MAVLink encoding (float32 parameters included) as over UDP. Requests are
    answered before `command` and `upload_mission` return; they are coroutines only so that
    `sitl.headless.fly` drives both ground stations.

    Args:
        endpoint: the vehicle's endpoint.
        vehicle_system_id: the vehicle's MAVLink system id.
        on_text: called with (severity, text) for every STATUSTEXT from the vehicle.
        messages_pending: whether the core has a message queued (after each frame delivered,
            the endpoint is then polled, as the daemon does after ground-station input).
    """

    def __init__(self, endpoint: GcsEndpoint, vehicle_system_id: int,
                 on_text: Callable[[int, str], None],
                 messages_pending: Callable[[], bool]) -> None:
        super().__init__(vehicle_system_id, on_text)
        self._endpoint = endpoint
        self._messages_pending = messages_pending
        self._outbox: list[bytes] = []
        self.now = 0.0
        endpoint.add_channel(GCS_CHANNEL)

    def _transmit(self, frame: bytes) -> None:
        self._outbox.append(frame)

    def exchange(self) -> None:
        """Deliver what this side sent and read what the endpoint answered, until both are
        quiet (an answer may lead to the next request: a mission upload)."""
        endpoint = self._endpoint
        while True:
            outgoing, self._outbox = self._outbox, []
            for frame in outgoing:
                endpoint.receive_data(GCS_CHANNEL, frame, self.now)
                if self._messages_pending():
                    endpoint.poll(self.now)
            incoming = [frame for channel, frame in endpoint.data_to_send()
                        if channel == GCS_CHANNEL]  # the companion's share is dropped
            for frame in incoming:
                self.receive(frame)
            endpoint.tlog_records()  # no .tlog in process; drained so it does not grow
            endpoint.events()  # reboot, shutdown and storage requests: nothing to act on here
            if not outgoing and not incoming:
                return

    async def command(self, command: int, params: Sequence[float], timeout_s: float) -> int:
        """COMMAND_LONG; returns the ACK's MAV_RESULT. Raises GcsTimeout without an ACK."""
        self.send_command(command, params)
        self.exchange()
        if command not in self.acks:
            raise GcsTimeout(f"no COMMAND_ACK for {enum_name('MAV_CMD', command)}")
        return self.acks.pop(command)

    async def synchronise(self, timeout_s: float) -> bool:
        """Everything sent so far delivered and answered (at once, in process): True."""
        self.exchange()
        return True

    async def set_param(self, name: str, value: float, timeout_s: float) -> ParamAnswer:
        """PARAM_SET; returns the vehicle's answer. Raises GcsTimeout without an echo."""
        self.send_param_set(name, value)
        self.exchange()
        answer = self.param_answer(name)
        if answer is None:
            raise GcsTimeout(f"no PARAM_VALUE or PARAM_ERROR for {name}")
        return answer

    async def upload_mission(self, items: Sequence[Item], timeout_s: float) -> int:
        """The mission upload protocol; returns the final MAV_MISSION_RESULT. Raises
        GcsTimeout when the endpoint stops answering before its MISSION_ACK."""
        upload = self.start_upload(items)
        try:
            self.exchange()
        finally:
            self.finish_upload(upload)
        if upload.result is None:
            raise GcsTimeout(f"mission upload stalled after item {upload.last_sent} of "
                             f"{len(upload.items)}")
        return upload.result


class InProcessCompanion:
    """The simulated companion computer (`sitl.companion`) wired straight to a `GcsEndpoint`
    on its own channel: each fix due goes to the endpoint as the MAVLink frame the companion
    sends the daemon over UDP.

    Args:
        endpoint: the vehicle's endpoint.
        vehicle_system_id: the vehicle's MAVLink system id (the companion shares it).
        kind: the fix source's name (`--fixes`: apriltag or usbl).
        source: the fix source.
        messages_pending: whether the core has a message queued (after each frame delivered,
            the endpoint is then polled, as the daemon does after ground-station input).
    """

    def __init__(self, endpoint: GcsEndpoint, vehicle_system_id: int, kind: str,
                 source: FixSource, messages_pending: Callable[[], bool]) -> None:
        self._endpoint = endpoint
        self._codec = companion_codec(vehicle_system_id, kind)
        self._kind = kind
        self._source = source
        self._messages_pending = messages_pending
        self.sent = 0
        endpoint.add_channel(COMPANION_CHANNEL)

    def send_due(self, t_s: float, state: PlantState) -> bool:
        """Measure the plant's truth at `t_s` and deliver the fixes due; True when any went."""
        north_m, east_m, depth_m = state.eta[0], state.eta[1], state.eta[2]
        fixes = self._source.sample(t_s, north_m, east_m, depth_m)
        for fix in fixes:
            frame = self._codec.pack(fix_message(self._kind, fix))
            self._endpoint.receive_data(COMPANION_CHANNEL, frame, t_s)
            if self._messages_pending():
                self._endpoint.poll(t_s)
            self.sent += 1
        return bool(fixes)


class _Wait:
    """What the script awaits on `_ScriptClock.wait_until`: resumed at vehicle time t_s."""

    def __init__(self, t_s: float) -> None:
        self.t_s = t_s

    def __await__(self) -> Generator[_Wait, None, None]:
        yield self


class _ScriptClock:
    """Vehicle time for the ground station's script (sitl.headless.VehicleClock)."""

    def __init__(self) -> None:
        self.t_s = 0.0

    def wait_until(self, t_s: float) -> _Wait:
        return _Wait(t_s)


class _Script:
    """The ground station's coroutine, resumed when the vehicle time it waits for is reached."""

    def __init__(self, coroutine: Coroutine[Any, Any, None]) -> None:
        self._coroutine = coroutine
        self._wake_s = 0.0
        self.done = False

    def run_due(self, t_s: float) -> None:
        """Run it until it waits for a later time or ends.

        Raises:
            ActionRefused: the vehicle refused a request (the script ends).
        """
        if self.done or not reached(self._wake_s, t_s):
            return
        try:
            wait = self._coroutine.send(None)
        except StopIteration:
            self.done = True
            return
        assert isinstance(wait, _Wait), f"the script awaited {wait!r}, not vehicle time"
        self._wake_s = wait.t_s

    def close(self) -> None:
        """Abandon it (the run ended first)."""
        self._coroutine.close()


@dataclass(frozen=True, slots=True)
class InProcessResult:
    """What an in-process run did.

    Attributes:
        status: the exit status (0 clean, 1 failed).
        reason: why it stopped.
        failure: what failed, or None.
        ticks: ticks recorded (tick 0 included).
        wall_s: wall-clock time of the loop (s), start-up excluded.
        items_reached: distinct mission items reached.
        mission_total: the mission's items (0 without a mission).
    """

    status: int
    reason: StopReason
    failure: str | None
    ticks: int
    wall_s: float
    items_reached: int
    mission_total: int


class InProcessRun:
    """One in-process lockstep run: build with a config, then `run()`.

    Args:
        config: the run (lockstep only: config.speedup must be None, the daemon SPAWN).
        say: prints one line for the operator.
        tick_log: write the daemon's per-tick log (`log.bin`) under config.log_dir.
        observer: called for every recorded tick (campaign metrics).
        wall_limit_s: raise RunTimeout when the loop has run this long (wall-clock s).

    Raises:
        ValueError: a config the in-process loop cannot run.
    """

    def __init__(self, config: RunnerConfig, say: Callable[[str], None], *,
                 tick_log: bool = True, observer: TickObserver | None = None,
                 wall_limit_s: float | None = None) -> None:
        if config.speedup is not None:
            raise ValueError("--in-process is lockstep only: it takes --speedup max (the "
                             "default with --in-process)")
        if config.daemon is not DaemonChoice.SPAWN:
            raise ValueError("--in-process runs the daemon's objects itself: no --no-autopilot "
                             "or --open-loop")
        if config.mcu is not McuChoice.EMULATOR:
            raise ValueError("--in-process runs the Python MCU emulator: --mcu firmware needs "
                             "the pty lockstep (--speedup max)")
        self._config = config
        self._say = say
        self._tick_log = tick_log
        self._observer = observer
        self._wall_limit_s = wall_limit_s
        self._reason: StopReason | None = None
        self._failure: str | None = None
        self._reported: tuple[int, int, int] | None = None
        self._record: TickRecord | None = None
        self._endpoint: GcsEndpoint | None = None
        self._clock = _ScriptClock()
        self._follow: MissionFollow | None = None
        self._mission: MissionResult | None = None
        self._floating_m = 0.0
        self._last_text = ""
        self._ticklog: BinLog | None = None
        self._identity: VehicleIdentity | None = None
        self._companion: InProcessCompanion | None = None

    def _stop(self, reason: StopReason, failure: str | None = None) -> None:
        if self._reason is None:
            self._reason, self._failure = reason, failure

    def run(self) -> InProcessResult:
        """Run until the duration, the mission's end, a refusal or Ctrl-C.

        Raises:
            VehicleFileError: the vehicle file cannot be used.
            OSError: the truth file or the tick log cannot be written.
            RunTimeout: the wall-clock limit was reached (the files are closed).
        """
        config = self._config
        model_file = config.vehicle_file
        mcu = SimulatedMcu(load_vehicle(model_file), config.plant_config(), seed=config.seed,
                           start_depth_m=config.start_depth_m)
        if config.actions.mission is not None:
            self._floating_m = mcu.plant.floating_depth_m((SURFACE_STROKE_MM,) * 4)
        line = FaultyLine(config.faults, np.random.Generator(
            np.random.PCG64([config.seed, FAULT_STREAM])))
        autopilot = load_core(model_file, DataStore(config.data_dir))
        self._banner()
        truth_file = None if config.truth_file is None else config.truth_file.open(
            "w", encoding="utf-8", newline="")
        version, git_hash = software_version()
        self._identity = VehicleIdentity(system_id=config.system_id,
                                         component_id=AUTOPILOT_COMPONENT_ID,
                                         sw_version=version, git_hash=git_hash)
        ticklog = None
        if self._tick_log:
            run_dir = make_run_dir(config.log_dir, time.time())
            ticklog = BinLog(run_dir / BINLOG_NAME, TickLayout(record_columns(TickRecord)),
                             Build(version, git_hash))
            ticklog.open_with(autopilot.params.values(), _param_default(autopilot))
        self._ticklog = ticklog
        try:
            sim = Simulation(mcu, McuEmulator(system_id=config.system_id), line,
                             None if truth_file is None else TruthWriter(truth_file),
                             hardware=HardwareFaultPlan(config.hardware))
            gcs, script = self._ground_station(autopilot)
            sim.warm_up()
            # As the daemon does after boot: what is loaded now (the dialects, numpy, the core)
            # lives for the whole run, and a full collection walking it costs milliseconds.
            # Unfrozen after the run, so a campaign worker's next run can collect this one.
            gc.collect()
            gc.freeze()
            wall_start_s = time.perf_counter()
            try:
                self._loop(sim, autopilot, gcs, script, ticklog)
            except KeyboardInterrupt:
                self._stop(StopReason.INTERRUPTED)
            finally:
                gc.unfreeze()
                if script is not None:
                    script.close()
            wall_s = time.perf_counter() - wall_start_s
        finally:
            if truth_file is not None:
                truth_file.close()
            if ticklog is not None:
                ticklog.close()
        reason = self._reason or StopReason.INTERRUPTED
        mission = self._mission or (None if self._follow is None
                                    else MissionResult(None, self._follow.completed_s))
        for text in report_lines(config, sim, reason, gcs, mission=mission):
            self._say(text)
        if self._failure is not None:
            self._say(f"sitl: FAILED: {self._failure}")
        ticks = sim.figures().ticks
        self._say(f"in-process lockstep: {ticks} ticks in {wall_s:.2f} s wall, "
                  f"{ticks * TICK_S / max(wall_s, 1e-9):.1f} x real time")
        return InProcessResult(
            status=1 if reason is StopReason.FAILED else 0, reason=reason, failure=self._failure,
            ticks=ticks + 1, wall_s=wall_s,
            items_reached=0 if gcs is None else len(set(gcs.items_reached)),
            mission_total=0 if config.actions.mission is None else len(config.actions.mission))

    def _ground_station(self, autopilot: Autopilot
                        ) -> tuple[InProcessGcs | None, _Script | None]:
        """The endpoint when a ground station or a companion talks to the vehicle, with the
        ground station and its script when there is one."""
        config = self._config
        source = fix_source(config.fixes, seed=config.seed + FIX_SEED_OFFSET)
        if not config.actions.any and source is None:
            return None, None
        assert self._identity is not None, "run() sets the identity first"
        endpoint = GcsEndpoint(autopilot, self._identity, 0.0, model=autopilot.vehicle)
        self._endpoint = endpoint
        if source is not None:
            self._companion = InProcessCompanion(endpoint, config.system_id, config.fixes,
                                                 source, lambda: autopilot.messages_pending)
        if not config.actions.any:
            return None, None
        gcs = InProcessGcs(endpoint, config.system_id, self._vehicle_text,
                           lambda: autopilot.messages_pending)

        async def script() -> None:
            await fly(gcs, config.actions, self._clock, Gate(), self._say)
            if config.actions.mission is not None:
                self._follow = MissionFollow(gcs, self._floating_m)

        return gcs, _Script(script())

    def _loop(self, sim: Simulation, autopilot: Autopilot, gcs: InProcessGcs | None,
              script: _Script | None, ticklog: BinLog | None) -> None:
        config = self._config
        last_tick = config.duration_ticks
        link = McuLink(timeout_s=SITL_MCU_TIMEOUT_S, system_id=config.system_id)
        emulator = sim.emulator
        observer = self._observer
        endpoint = self._endpoint
        deadline = (None if self._wall_limit_s is None
                    else time.perf_counter() + self._wall_limit_s)
        params_version = autopilot.params.version()
        param_default = _param_default(autopilot)
        while True:
            now = sim.t_s
            if deadline is not None and sim.tick % WALL_CHECK_EVERY_TICKS == 0 \
                    and time.perf_counter() > deadline:
                raise RunTimeout(f"still running after {self._wall_limit_s:g} s of wall time, "
                                 f"at t={now:.2f} s of vehicle time")
            link.receive_data(sim.transmit(), now)
            for event in link.events_received():
                if isinstance(event, SensorFrameReceived):
                    result = autopilot.tick(event.frame)
                    record = result.record
                    reported = (record.mode, record.armed, record.mission_seq)
                    if endpoint is not None and (
                            reported != self._reported or autopilot.messages_pending):
                        self._reported = reported
                        endpoint.poll(now)
                        self._exchange(gcs, now)
                    link.send_command(result.command)
                    emulator.receive_data(link.data_to_send(), now)
                    self._record = record
                    if ticklog is not None:
                        ticklog.append_row(record.row())
                        if autopilot.params.version() != params_version:
                            params_version = autopilot.params.version()
                            ticklog.append_params(autopilot.params.values(), param_default)
                elif isinstance(event, LinkRestored):
                    autopilot.mcu_link_restored()
            if gcs is not None and self._follow is not None:
                end = self._follow.check(now, sim.mcu.state)
                if end is not None:
                    self._follow = None
                    self._mission = end
                    if end.failure is None:
                        self._stop(StopReason.MISSION_END)
                    else:
                        self._stop(StopReason.FAILED, end.failure)
            if sim.tick == last_tick:
                self._stop(StopReason.DURATION)
            if observer is not None and self._record is not None:
                observer(self._record, sim.mcu.state)
            if self._reason is not None:
                sim.stop_recording()
                return
            # The fixes measured at this tick, the frame answered (as the pty runner sends them).
            if self._companion is not None and self._companion.send_due(now, sim.mcu.state):
                self._exchange(gcs, now)
            if script is not None and gcs is not None:
                self._clock.t_s = now
                gcs.now = now
                try:
                    script.run_due(now)
                    self._log_texts()
                except ActionRefused as exc:
                    self._stop(StopReason.FAILED, str(exc))
                if (sim.tick + 1) % GCS_HEARTBEAT_EVERY_TICKS == 0:
                    gcs.send_heartbeat()
                    self._exchange(gcs, now)
                if self._reason is not None:
                    sim.stop_recording()
                    return
            sim.advance()

    def _exchange(self, gcs: InProcessGcs | None, now: float) -> None:
        """The ground station's exchange with the endpoint (or, with none, what the endpoint
        sent dropped), then the vehicle's texts to the tick log."""
        if gcs is not None:
            gcs.now = now
            gcs.exchange()
        elif self._endpoint is not None:
            self._endpoint.data_to_send()
            self._endpoint.tlog_records()
            self._endpoint.events()
        self._log_texts()

    def _log_texts(self) -> None:
        """The texts the vehicle sent, to the tick log, as the daemon does each time it pumps
        its endpoint (between ticks, or before the row of a tick that changed the mode)."""
        if self._ticklog is not None and self._endpoint is not None:
            for text in self._endpoint.texts_sent():
                self._ticklog.append_text(text.text)

    def _banner(self) -> None:
        config = self._config
        vehicle = config.vehicle_file or "packaged default"
        start = ("floating at the surface" if config.start_depth_m is None
                 else f"at {config.start_depth_m:g} m")
        self._say(f"ReefGlider SITL: in-process lockstep, seed {config.seed}, vehicle {vehicle}, "
                  f"water {config.water_density_kg_m3:g} kg/m^3, starting {start}")
        perturbed = perturbation_text(config)
        if perturbed:
            self._say(f"  plant perturbed: {perturbed}")
        for fault in config.hardware:
            until = "" if fault.end_s is None else f" until {fault.end_s:g} s"
            self._say(f"  hardware fault: {fault.kind.value} at {fault.start_s:g} s{until}")
        self._say(f"  parameters and mission (read only): {config.data_dir.resolve()}")
        if self._tick_log:
            self._say(f"  tick log under: {config.log_dir.resolve()}")
        if config.truth_file is not None:
            self._say(f"  truth: {config.truth_file}")

    def _vehicle_text(self, severity: int, text: str) -> None:
        if text != self._last_text:
            self._say(f"vehicle: {text}")
        self._last_text = text


def _param_default(autopilot: Autopilot) -> Callable[[str], float]:
    """A parameter's default, as the daemon gives it to the tick log."""
    def default(name: str) -> float:
        return autopilot.params.spec(name).default
    return default


def check_param(name: str, value: float) -> tuple[str, float]:
    """One parameter override (`--param`, a scenario's `[params]`), checked before anything
    starts as the vehicle's parameter store will check its PARAM_SET: the name (any case) in
    the core's table, the value as the REAL32 it goes out as, within the range and whole for an
    integer parameter.

    Returns:
        The parameter's name and the value (an int for an integer parameter).

    Raises:
        ValueError: the name is unknown (the nearest names suggested) or the value refused.
    """
    store = ParamStore(default_param_specs())
    upper = name.upper()
    if store.index_of(upper) is None:
        names = [store.name_at(i) for i in range(store.count())]
        near = difflib.get_close_matches(upper, names, n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise ValueError(f"no parameter {name!r}{hint}; reefglider-gcs param show lists them")
    sent = float(np.float32(value))
    try:
        stored = store.set(upper, sent)
    except ParamError as exc:
        carried = f" (sent as the REAL32 {sent!r})" if sent != value else ""
        raise ValueError(f"{exc}{carried}") from None
    if store.spec(upper).type is ParamType.INT32:
        return upper, int(stored)
    return upper, float(value)


def run(config: RunnerConfig, say: Callable[[str], None]) -> int:
    """One in-process run (`reefglider-sitl --in-process`); returns the exit status.

    Raises:
        VehicleFileError: the vehicle file cannot be used.
        OSError: the truth file or the tick log cannot be written.
    """
    return InProcessRun(config, say).run().status
