"""The daemon: one boot of the autopilot as an asyncio task group around the sans-IO parts.

Theory of operation. Everything that decides is sans-IO (McuLink, Autopilot, GcsEndpoint);
this module only moves bytes and time between them and the OS:

- Serial bytes arrive in a reader callback (`SerialLink`, loop.add_reader). Each
  `SensorFrameReceived` runs `Autopilot.tick` and the command is written in that same callback,
  before control returns to the loop: the tick never waits on a ground station, a log or the
  disk. The tick's record goes to the per-tick log's memory buffer; its latency to `PerfStats`.
  A tick that changed the mode, the armed state or the current mission item, or left an
  operator message queued, has the endpoint polled at once, before the command is written, so
  that ground stations hear of it (HEARTBEAT, MISSION_ITEM_REACHED, MISSION_CURRENT,
  STATUSTEXT) in the same tick, and a ground-station request that left a message does the same:
  SITL's lockstep relies on it to end a mission at the same tick in every run, and to log each
  text at the same place.
- The MCU link's silence timer (`McuLink.next_deadline`) is the wall-clock watchdog: one
  `loop.call_at`, armed lazily (it only moves later while frames flow, so an early wake just
  re-arms), calls `mcu_link_lost()` / `mcu_link_restored()` on the core and keeps heartbeats
  flowing to ground stations regardless.
- Ground-station bytes are drained from `GcsInbox` in bounded slices into `GcsEndpoint`, which
  is pumped on its own `next_deadline` with one loop timer (aioquic style). Its output goes to
  the transports without blocking, and to the `.tlog`.
- Tasks in the one TaskGroup: the serial link (reconnecting), the PM reporter, the persister,
  the log flusher. Timers and transports are callbacks owned by this object.

Shutdown (SIGINT, SIGTERM, or MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1=2): the core is asked
to HOLD (`Autopilot.request_hold`), so the answer to the next sensor frame tells the pistons to
HOLD and the tick log records that command (the MCU accepts only a command for a tick it
has sent and newer than the one in force; if no frame comes within HOLD_WAIT_S, or the serial
port is or goes down, the MCU's watchdog takes over); the serial task is cancelled and the
ground-station sockets closed; then the persister and the log flusher finish their last writes
(and the signing timestamp its last save) and the files close.

MAVLink 2 signing: the key file (`--signing-key`, `signing_files`) is read at each boot, and a
key file others could read stops the daemon before anything starts; the endpoint does the
signing, and asks for the key to be stored (SETUP_SIGNING) and the timestamp to be saved (at
boot and every 30 s of it), which happens here, off the loop for the timestamp.

A reboot request (param1=1) does the same and then boots again in the same process: a clean
restart of the task group with every object rebuilt, the parameters and the mission read back
from disk, and a new log folder. The process (its pid, its pty and its supervisor, e.g. SITL's
runner) stays; a re-exec would also reload the code, but would have to rebuild argv and close
every descriptor by hand, and could not be exercised by an in-process test.

An exception escaping the core in the serial callback is a bug: it is logged and the daemon
stops with exit status 1 without sending HOLD, so the MCU's 500 ms watchdog surfaces the
vehicle. An exception from the ground-station side is caught at the endpoint's service
boundary (or, as a last resort, around the endpoint call), that input dropped, and logged once
with its traceback and then as a count (`gcs.faults`); the vehicle keeps flying and talking.
"""

from __future__ import annotations

import asyncio
import enum
import functools
import gc
import json
import logging
import logging.handlers
import shutil
import signal
import subprocess
from collections.abc import Hashable, Sequence
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega

from autopilot.core.autopilot import Autopilot, TickRecord
from autopilot.core.mission_items import check_mission
from autopilot.core.params import ParamStore, default_param_specs
from autopilot.core.settings import mission_limits
from autopilot.core.state import Severity, StatusText
from autopilot.model.vehicle import load_vehicle
from autopilot.protocol.dialect import reefglider_mcu
from autopilot.protocol.gcs.events import (
    LogEraseRequested,
    RebootRequested,
    ShutdownRequested,
    StorageWriteRequested,
    SystemTimeReceived,
)
from autopilot.protocol.gcs.faults import FaultLog, FaultReport
from autopilot.protocol.gcs.log_service import LogTransferConfig
from autopilot.protocol.gcs.signing import (
    SigningEvent,
    SigningKeyChanged,
    SigningTimestampDue,
    boot_timestamp,
)
from autopilot.protocol.gcs_endpoint import GcsEndpoint, VehicleIdentity
from autopilot.protocol.mavlink_codec import require_crc_check
from autopilot.protocol.mcu_link import (
    AUTOPILOT_COMPONENT_ID,
    LinkLost,
    LinkRestored,
    McuLink,
    SensorFrameReceived,
    TickGap,
)
from autopilot.runtime import dataflash
from autopilot.runtime.clock import LoopClock, process_cpu_s, resident_mb
from autopilot.runtime.config import Config, GcsTransport
from autopilot.runtime.gcs_transport import (
    GcsChannel,
    GcsInbox,
    Transport,
    make_transport,
    open_or_explain,
)
from autopilot.runtime.logs import (
    BINLOG_NAME,
    DAEMON_LOG_NAME,
    PM_NAME,
    TLOG_NAME,
    BinLog,
    BufferedLog,
    LogFlusher,
    Tlog,
    make_run_dir,
    move_logs,
)
from autopilot.runtime.perf import PM_PERIOD_S, PerfStats
from autopilot.runtime.run_logs import RunLogs
from autopilot.runtime.scheduling import request_realtime
from autopilot.runtime.serial_port import SerialLink
from autopilot.runtime.signing_files import read_key, read_timestamp, write_key, write_timestamp
from autopilot.runtime.storage import DataStore, Persister
from autopilot.runtime.trim_store import TrimSaver, load_trim

logger = logging.getLogger(__name__)

DAEMON_LOG_MAX_BYTES = 4 * 1024 * 1024
DAEMON_LOG_BACKUPS = 4
"""`daemon.log` is rotated by size (daemon.log.1 ... .4): at most 20 MB of text per boot, however
long it runs and whatever repeats in it."""
RUN_DIR_RETRY_S = 60.0  # after a new log folder could not be made
HOLD_WAIT_S = 0.5  # how long shutdown waits for a frame to answer with HOLD (the MCU's watchdog)


class Outcome(enum.Enum):
    """How one boot ended."""

    STOP = enum.auto()  # signal or shutdown request: exit 0
    REBOOT = enum.auto()  # reboot request: boot again
    FAILED = enum.auto()  # a bug in the control path: exit 1


def software_version() -> tuple[tuple[int, int, int], str]:
    """The package version as (major, minor, patch) and the short git hash of the source tree
    ("" when it is not a git checkout)."""
    try:
        text = metadata.version("reefglider-autopilot")
    except metadata.PackageNotFoundError:
        text = "0.0.0"
    parts = [int(part) if part.isdigit() else 0 for part in text.split(".")[:3]]
    major, minor, patch = (parts + [0, 0, 0])[:3]
    try:
        git_hash = subprocess.run(
            ["git", "rev-parse", "--short=8", "HEAD"], cwd=Path(__file__).parent,
            capture_output=True, text=True, timeout=5.0, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        git_hash = ""
    return (major, minor, patch), git_hash


def load_core(vehicle_file: Path | None, store: DataStore,
              overlays: Sequence[Path] = ()) -> Autopilot:
    """The core with the vehicle file (None: the packaged one) and its overlays, the learned
    trim (`trim_store`: it replaces the file's trim offsets when it was learned on the same
    file), the stored parameters and the stored mission (SITL's in-process lockstep builds its
    core with this too).

    What could not be used is reported through the core's STATUSTEXT queue (and logged).

    Raises:
        VehicleFileError: the vehicle file or an overlay cannot be used.
    """
    params = ParamStore(default_param_specs())
    notices = store.load_params(params)
    configured = load_vehicle(vehicle_file, overlays)
    vehicle, learned_s, messages = load_trim(store, configured)
    notices += messages
    autopilot = Autopilot(vehicle, params, trim_learned_s=learned_s,
                          configured_offsets=configured.offsets)
    items, messages = store.load_mission()
    notices += messages
    if items:
        check = check_mission(items, mission_limits(params.value))
        refusal = None if check.accepted else check.reason
        if refusal is None:
            decision = autopilot.replace_mission(items)
            refusal = None if decision.accepted else decision.reason
        if refusal is not None:
            notices += [StatusText(Severity.WARNING, f"stored mission refused: {refusal}"),
                        store.move_aside(store.mission_path, refusal, "no mission",
                                         tag="refused")]
    for notice in notices:
        autopilot.notify(notice)
    return autopilot


class Daemon:
    """One boot: the parts and their wiring. Build it inside the loop, then `await run()`.

    Args:
        config: the command line.
        clock: the loop's clock.
        run_dir: this boot's log folder (exists).
        identity: what the GCS endpoint reports as the vehicle's version.
        autopilot: the core, loaded (`load_core`); the constructor does no I/O.
        store: the data directory the core was loaded from.
        signing_key: the MAVLink 2 signing key read at boot (`signing_files.read_key`).
        signing_timestamp: the saved signing timestamp (`signing_files.read_timestamp`).
        daemon_log: the handler writing `daemon.log` in run_dir (`open_daemon_log`), moved
            with the other logs to each new run folder; closed by whoever opened it.
    """

    def __init__(self, config: Config, clock: LoopClock, run_dir: Path,
                 identity: VehicleIdentity, autopilot: Autopilot,
                 store: DataStore, signing_key: bytes | None = None,
                 signing_timestamp: int = 0,
                 daemon_log: logging.Handler | None = None) -> None:
        self._config = config
        self._clock = clock
        self._loop = asyncio.get_running_loop()
        self.run_dir = run_dir
        self._stop = asyncio.Event()
        self.outcome = Outcome.STOP

        self.autopilot = autopilot
        self._persister = Persister(store, autopilot.params, autopilot,
                                    notify=autopilot.notify,
                                    trim=TrimSaver(store, autopilot.trim, autopilot.vehicle.name))
        self._store = store
        self._signing_key = signing_key
        self._background: set[asyncio.Task[None]] = set()

        self._mcu = McuLink(timeout_s=config.mcu_timeout_s, system_id=config.system_id)
        self._serial = SerialLink(config.serial, self._on_serial_data, self._on_serial_state)
        self._open_failures_at_loss = 0
        self._mcu_timer: asyncio.TimerHandle | None = None
        self._mcu_timer_at: float | None = None
        self._hold_requested = False
        self._hold_sent = False
        self._hold_over = asyncio.Event()  # HOLD sent, or the serial port down
        self._reported: tuple[int, int, int] | None = None
        self.perf = PerfStats(clock.now(), process_cpu_s())

        self.binlog = BinLog(run_dir / BINLOG_NAME,
                             dataflash.TickLayout(dataflash.record_columns(TickRecord)),
                             dataflash.Build(identity.sw_version, identity.git_hash),
                             lambda: self._clock.now() + self._clock.unix_offset_s)
        max_bytes = None if config.log_max_mb is None else round(config.log_max_mb * 1e6)
        self.run_logs = RunLogs(config.log_dir, run_dir, lambda: self.binlog.bytes_written,
                                max_bytes, self._tell_operator)
        self.endpoint = GcsEndpoint(
            self.autopilot, identity, clock.now(), signing_key=signing_key,
            signing_timestamp=boot_timestamp(signing_timestamp, clock.now() + clock.unix_offset_s),
            log_files=self.run_logs,
            log_transfer=LogTransferConfig(bytes_per_s=config.log_rate_kb_s * 1e3),
            model=autopilot.vehicle)
        self._inbox = GcsInbox(self._loop, self)
        self._transports: list[Transport] = []
        self._channel_transport: dict[Hashable, Transport] = {}
        self._gcs_timer: asyncio.TimerHandle | None = None
        self._gcs_faults = FaultLog()
        self.gcs_errors = 0

        self._params_version = autopilot.params.version()
        self.tlog = Tlog(run_dir / TLOG_NAME, clock.unix_offset_s)
        self._pm_log = BufferedLog(run_dir / PM_NAME)
        self._flusher = LogFlusher([self.binlog, self.tlog, self._pm_log], self._tell_operator,
                                   after_flush=self._next_run_dir_when_full)
        self.daemon_log = daemon_log
        self._next_move_at = clock.now()

    # ------------------------------------------------------------------ life cycle

    def request_stop(self, outcome: Outcome = Outcome.STOP) -> None:
        """End this boot (from a signal handler or an event)."""
        if not self._stop.is_set():
            self.outcome = outcome
            self._stop.set()

    @property
    def transports(self) -> tuple[Transport, ...]:
        """The open ground-station transports (their local addresses, for tests)."""
        return tuple(self._transports)

    @property
    def serial(self) -> SerialLink:
        """The MCU's serial link (its counters)."""
        return self._serial

    @property
    def inbox(self) -> GcsInbox:
        """Ground-station bytes waiting to be parsed (its per-channel counters)."""
        return self._inbox

    async def run(self) -> Outcome:
        """Run until a stop; returns how the boot ended."""
        self.binlog.open_with(self.autopilot.params.values(), self._param_default)
        await self.run_logs.scan()
        self.tlog.open()
        self._pm_log.open()
        try:
            for url in self._config.gcs:
                transport = make_transport(url, self, self._inbox)
                self._transports.append(transport)  # before open: udpout opens its channel
                await open_or_explain(transport)
            self._pump_gcs()
            async with asyncio.TaskGroup() as group:
                serial_task = group.create_task(self._serial.run())
                pm_task = group.create_task(self._report_perf())
                group.create_task(self._persister.run())
                group.create_task(self._flusher.run())
                group.create_task(self.run_logs.run())
                await self._stop.wait()
                if self.outcome is not Outcome.FAILED:
                    await self._hold_pistons()
                serial_task.cancel()
                pm_task.cancel()
                self._close_gcs()
                self._cancel_timers()
                self._write_perf(final=True)
                if self._signing_key is not None:
                    await self._save_signing_timestamp(
                        self.endpoint.signing_timestamp(self._clock.now()))
                self._persister.stop()
                self._flusher.stop()
                self.run_logs.stop()
        finally:
            self._close_gcs()
            self._cancel_timers()
            self._flusher.stop()
            for log in (self.binlog, self.tlog, self._pm_log):
                log.close()
        logger.info("boot ended: %s", self.outcome.name)
        return self.outcome

    async def _hold_pistons(self) -> None:
        """Answer the next sensor frame with HOLD (see the module docstring)."""
        self.autopilot.request_hold()
        self._hold_requested = True
        if not self._serial.connected:
            self._hold_over.set()
        try:
            await asyncio.wait_for(self._hold_over.wait(), HOLD_WAIT_S)
        except TimeoutError:
            logger.warning("no sensor frame within %.0f ms: HOLD not sent, the MCU's watchdog "
                           "takes over", HOLD_WAIT_S * 1e3)
            return
        if not self._hold_sent:
            logger.info("the MCU serial port is down: HOLD not sent, the MCU's watchdog takes over")

    def _close_gcs(self) -> None:
        for transport in self._transports:
            transport.close()
        self._transports.clear()

    def _cancel_timers(self) -> None:
        for handle in (self._mcu_timer, self._gcs_timer):
            if handle is not None:
                handle.cancel()
        self._mcu_timer = self._gcs_timer = None

    # ------------------------------------------------------------------ the MCU side

    def _on_serial_state(self, connected: bool) -> None:
        """The serial device went away (USB unplugged: it is reopened by path as soon as it is
        back) or came back; both are logged and told to the operator. While stopping, a lost
        port ends the wait to answer a frame with HOLD."""
        device = self._config.serial.device
        if not connected:
            if self._hold_requested:
                self._hold_over.set()
            if self._stop.is_set():
                logger.info("MCU serial %s closed while stopping", device)
                return
            self._open_failures_at_loss = self._serial.open_failures
            logger.warning("MCU serial %s lost; reopening it when it returns (the link "
                           "watchdog reports the silence meanwhile)", device)
            self.autopilot.notify(StatusText(Severity.WARNING, "MCU serial lost, reconnecting"))
        elif self._serial.opens > 1:
            logger.warning("MCU serial %s back after %d failed opens (open number %d)", device,
                           self._serial.open_failures - self._open_failures_at_loss,
                           self._serial.opens)
            self.autopilot.notify(StatusText(Severity.NOTICE, "MCU serial reconnected"))

    def _on_serial_data(self, data: bytes, now: float) -> None:
        try:
            self._mcu.receive_data(data, now)
            for event in self._mcu.events_received():
                if isinstance(event, SensorFrameReceived):
                    result = self.autopilot.tick(event.frame)
                    record = result.record
                    reported = (record.mode, record.armed, record.mission_seq)
                    if reported != self._reported or self.autopilot.messages_pending:
                        self._reported = reported
                        self._report_now()
                    command = result.command
                    if self._hold_requested and not self._hold_sent:
                        logger.info("pistons told to HOLD at %s mm",
                                    ", ".join(f"{mm:.1f}" for mm in command.target_mm))
                        self._hold_sent = True
                        self._hold_over.set()
                    self._mcu.send_command(command)
                    self._serial.write(self._mcu.data_to_send())
                    self.perf.record_tick(self._clock.now() - event.now)
                    self.binlog.append_row(result.record.row())
                    if self.autopilot.params.version() != self._params_version:
                        self._params_version = self.autopilot.params.version()
                        self.binlog.append_params(self.autopilot.params.values(),
                                                  self._param_default)
                elif isinstance(event, TickGap):
                    if event.got > event.expected:
                        self.perf.record_missed(event.got - event.expected)
                    else:
                        logger.warning("MCU restarted: tick %d after %d", event.got,
                                       event.expected - 1)
                elif isinstance(event, LinkRestored):
                    logger.info("MCU link restored")
                    self.autopilot.mcu_link_restored()
            self._arm_mcu_timer()
        except Exception:
            logger.exception("the control path failed; stopping without HOLD "
                             "(the MCU watchdog surfaces the vehicle)")
            self.request_stop(Outcome.FAILED)

    def _logs_bytes(self) -> int:
        return self.binlog.bytes_written + self.tlog.bytes_written + self._pm_log.bytes_written

    async def _next_run_dir_when_full(self) -> None:
        """Go on in a new run folder once this one's logs reach `--log-file-mb`.

        A folder that cannot be made (a full or read-only disk) is logged, and tried again
        after RUN_DIR_RETRY_S; the logs go on where they are meanwhile."""
        now = self._clock.now()
        if self._logs_bytes() < self._config.log_file_mb * 1e6 or now < self._next_move_at:
            return
        old = self.run_dir
        try:
            new = await asyncio.to_thread(make_run_dir, self._config.log_dir,
                                          now + self._clock.unix_offset_s)
        except OSError as err:
            logger.error("log folder %s is full (%.0f MB) but no new one can be made: %s; "
                         "logging goes on there", old.name, self._logs_bytes() / 1e6, err)
            self._next_move_at = now + RUN_DIR_RETRY_S
            return
        try:
            await move_logs([(self.binlog, new / BINLOG_NAME), (self.tlog, new / TLOG_NAME),
                             (self._pm_log, new / PM_NAME)])
        except OSError as err:
            if self.binlog.path.parent == old:
                logger.error("cannot start the logs in %s: %s; logging goes on in %s",
                             new.name, err, old.name)
                await asyncio.to_thread(shutil.rmtree, new, True)
                self._next_move_at = now + RUN_DIR_RETRY_S
                return
            logger.error("the end of %s's logs was not written: %s", old.name, err)
        self.run_dir = new
        self.run_logs.moved_to(new)
        logger.info("log folder %s reached %g MB: the logs go on in %s", old.name,
                    self._config.log_file_mb, new.name)
        if self.daemon_log is not None:
            close_daemon_log(self.daemon_log)
            self.daemon_log = open_daemon_log(new)
            logger.info("the logs go on here from %s, which reached %g MB", old.name,
                        self._config.log_file_mb)

    def _tell_operator(self, text: str, problem: bool) -> None:
        """A STATUSTEXT from the runtime (logs): ERROR for a problem, INFO otherwise."""
        self.autopilot.notify(StatusText(Severity.ERROR if problem else Severity.INFO, text))
        self._pump_gcs()

    def _param_default(self, name: str) -> float:
        return self.autopilot.params.spec(name).default

    def _arm_mcu_timer(self) -> None:
        deadline = self._mcu.next_deadline()
        if deadline is None:
            return
        if self._mcu_timer is not None and self._mcu_timer_at is not None \
                and self._mcu_timer_at <= deadline:
            return  # it fires early and re-arms: no cancel/arm on every frame
        if self._mcu_timer is not None:
            self._mcu_timer.cancel()
        self._mcu_timer_at = deadline
        self._mcu_timer = self._loop.call_at(deadline, self._on_mcu_timer)

    def _on_mcu_timer(self) -> None:
        self._mcu_timer = None
        self._mcu_timer_at = None
        self._mcu.handle_timer(self._clock.now())
        for event in self._mcu.events_received():
            if isinstance(event, LinkLost):
                logger.warning("MCU link silent for %.0f ms", self._config.mcu_timeout_s * 1e3)
                self.autopilot.mcu_link_lost()
        self._arm_mcu_timer()
        self._pump_gcs()  # the core's status changed: let the endpoint say so

    # ------------------------------------------------------------------ the GCS side

    def channel_opened(self, channel: GcsChannel) -> None:
        """A transport has a new partner."""
        datagram = True
        for transport in self._transports:
            if str(transport.url) == channel.url:
                self._channel_transport[channel] = transport
                datagram = transport.url.transport is not GcsTransport.TCPIN
                break
        self.endpoint.add_channel(channel, datagram=datagram)
        self._pump_gcs()

    def channel_closed(self, channel: GcsChannel) -> None:
        """A partner went away."""
        self._channel_transport.pop(channel, None)
        self.endpoint.remove_channel(channel)

    def data_received(self, channel: GcsChannel, data: bytes) -> None:
        """A bounded slice of a partner's bytes, from the inbox."""
        now = self._clock.now()
        self._gcs_faults.guard("ground-station input",
                               lambda: self.endpoint.receive_data(channel, data, now), None, now)
        if self.autopilot.messages_pending:  # a request made the core say something
            self._report_now()
            return
        self._pump_gcs()

    def _report_now(self) -> None:
        """Poll the endpoint now (the tick or request changed what ground stations are told
        of)."""
        now = self._clock.now()
        self._gcs_faults.guard("ground-station poll", lambda: self.endpoint.poll(now), None, now)
        self._pump_gcs()

    def _on_gcs_timer(self) -> None:
        self._gcs_timer = None
        now = self._clock.now()
        self._gcs_faults.guard("ground-station poll", lambda: self.endpoint.poll(now), None, now)
        self._pump_gcs()

    def _pump_gcs(self) -> None:
        """Send what the endpoint has, log it, act on its events, re-arm its timer."""
        for channel, data in self.endpoint.data_to_send():
            transport = self._channel_transport.get(channel)
            if transport is not None and isinstance(channel, GcsChannel):
                transport.send(channel, data)
        for now, raw in self.endpoint.tlog_records():
            self.tlog.append_message(now, raw)
        for text in self.endpoint.texts_sent():
            self.binlog.append_text(text.text)
        self._gcs_faults.poll(self._clock.now())
        for report in self.endpoint.fault_reports() + self._gcs_faults.drain():
            self.gcs_errors += report.count
            _log_fault(report)
        for event in self.endpoint.events():
            if isinstance(event, RebootRequested):
                logger.info("reboot requested by a ground station")
                self.request_stop(Outcome.REBOOT)
            elif isinstance(event, ShutdownRequested):
                logger.info("shutdown requested by a ground station")
                self.request_stop(Outcome.STOP)
            elif isinstance(event, StorageWriteRequested):
                done = functools.partial(self._storage_written, event.token)
                self._persister.request_write(event.params, event.mission, done)
            elif isinstance(event, LogEraseRequested):
                logger.info("log erase requested by a ground station")
                self.run_logs.request_erase()
            elif isinstance(event, SystemTimeReceived):
                logger.debug("ground station time %d us", event.unix_time_us)
            else:
                self._on_signing_event(event)
        if self._transports:
            deadline = self.endpoint.next_deadline()
            if self._gcs_timer is not None:
                self._gcs_timer.cancel()
                self._gcs_timer = None
            if deadline is not None:
                self._gcs_timer = self._loop.call_at(deadline, self._on_gcs_timer)

    def _on_signing_event(self, event: SigningEvent) -> None:
        if isinstance(event, SigningKeyChanged):
            self._signing_key = event.key
            try:
                write_key(self._config.signing_key_path, event.key)
            except OSError as err:
                logger.error("signing key not saved in %s: %s", self._config.signing_key_path, err)
                self.autopilot.notify(StatusText(Severity.ERROR,
                                                 f"signing key not saved: {err.strerror}"))
        elif isinstance(event, SigningTimestampDue):
            task = self._loop.create_task(self._save_signing_timestamp(event.timestamp))
            self._background.add(task)
            task.add_done_callback(self._background.discard)
        else:
            logger.warning("MAVLink signing: refused packets from %d/%d on %s%s",
                           event.partner.system_id, event.partner.component_id,
                           event.partner.channel,
                           f" and {event.others} other partners" if event.others else "")

    async def _save_signing_timestamp(self, timestamp: int) -> None:
        try:
            await asyncio.to_thread(write_timestamp, self._store, timestamp)
        except OSError as err:
            logger.error("signing timestamp not saved: %s", err)

    def _storage_written(self, token: int, ok: bool) -> None:
        self.endpoint.finish_command(token, ok, self._clock.now())
        self._pump_gcs()

    # ------------------------------------------------------------------ the PM record

    async def _report_perf(self) -> None:
        while True:
            await asyncio.sleep(PM_PERIOD_S)
            self._write_perf(final=False)

    def _write_perf(self, final: bool) -> None:
        record = self.perf.close_window(self._clock.now(), process_cpu_s(), resident_mb())
        stats = self._mcu.stats
        line = {"type": "PM", **asdict(record), "crc_errors": stats.crc_errors,
                "garbage_bytes": stats.garbage_bytes, "frames_lost": stats.frames_lost,
                "serial_dropped_bytes": self._serial.bytes_dropped,
                "gcs_errors": self.gcs_errors}
        logger.info("%s crc=%d lost=%d", record.describe(), stats.crc_errors, stats.frames_lost)
        self._pm_log.append((json.dumps(line) + "\n").encode())
        if final:
            summary = self.perf.summary()
            self._pm_log.append((json.dumps({"type": "RUN", **asdict(summary)}) + "\n").encode())
            logger.info("run: ticks=%d late=%d missed=%d p50=%.3fms p99=%.3fms max=%.3fms",
                        summary.ticks, summary.late_ticks, summary.missed_ticks,
                        summary.p50_latency_s * 1e3, summary.p99_latency_s * 1e3,
                        summary.max_latency_s * 1e3)


def _log_fault(report: FaultReport) -> None:
    """A ground-station fault: the first time with its traceback, then counts."""
    if report.first:
        logger.error("%s failed, input dropped (repeats are counted): %s", report.where,
                     report.error, exc_info=report.exception)
    else:
        logger.error("%s failed %d more times (%d in all): %s", report.where, report.count,
                     report.total, report.error)


async def run_boot(config: Config, identity: VehicleIdentity) -> Outcome:
    """One boot: a log folder, the daemon, signal handlers for its lifetime."""
    signing_key = read_key(config.signing_key_path)  # a bad key file: refused before anything
    loop = asyncio.get_running_loop()
    clock = LoopClock(loop)
    run_dir = make_run_dir(config.log_dir, clock.now() + clock.unix_offset_s)
    handler = open_daemon_log(run_dir)
    daemon: Daemon | None = None
    try:
        logger.info("boot: logs in %s, data in %s", run_dir, config.data_dir)
        if config.realtime_priority is not None:
            request_realtime(config.realtime_priority)
        store = DataStore(config.data_dir)
        daemon = Daemon(config, clock, run_dir, identity, load_core(config.vehicle_file, store,
                                                                 config.vehicle_overlays),
                        store, signing_key=signing_key, signing_timestamp=read_timestamp(store),
                        daemon_log=handler)
        # Everything loaded so far (the MAVLink dialects' thousands of classes, the core) lives
        # for the whole boot; a full collection walking it takes 8-12 ms, which showed as the
        # p99 of the frame-to-command latency. Freezing it leaves the collector only what the
        # loop allocates from here on.
        gc.collect()
        gc.freeze()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, daemon.request_stop)
        try:
            return await daemon.run()
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
    finally:
        close_daemon_log(handler if daemon is None or daemon.daemon_log is None
                         else daemon.daemon_log)


def open_daemon_log(run_dir: Path) -> logging.Handler:
    """Start writing the daemon's logging output to `run_dir`/daemon.log (rotated by size)."""
    handler = logging.handlers.RotatingFileHandler(
        run_dir / DAEMON_LOG_NAME, maxBytes=DAEMON_LOG_MAX_BYTES, backupCount=DAEMON_LOG_BACKUPS)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    logging.getLogger().addHandler(handler)
    return handler


def close_daemon_log(handler: logging.Handler) -> None:
    """Stop writing through a handler from `open_daemon_log`."""
    logging.getLogger().removeHandler(handler)
    handler.close()


async def run(config: Config) -> int:
    """Boot, and boot again after each reboot request, until a stop.

    Returns:
        The process exit status: 0 after a clean stop, 1 after a failure of the control path.

    Raises:
        LocalLinkError: pymavlink was imported with MAV_IGNORE_CRC set (nothing has started).
    """
    require_crc_check(ardupilotmega, reefglider_mcu)
    # pymavlink logs every signed frame's fate ("new stream", "sig mismatch") at INFO, before
    # it has checked the signature: anyone could fill the log. Refusals are counted instead.
    logging.getLogger("pymavlink").setLevel(logging.WARNING)
    version, git_hash = software_version()
    identity = VehicleIdentity(system_id=config.system_id, component_id=AUTOPILOT_COMPONENT_ID,
                               sw_version=version, git_hash=git_hash)
    while True:
        outcome = await run_boot(config, identity)
        if outcome is Outcome.STOP:
            return 0
        if outcome is Outcome.FAILED:
            return 1
        logger.info("rebooting")
