"""The control core's facade: one `tick` per sensor frame turns it into one piston command.

`Autopilot` implements `autopilot.core.api.VehicleApi` for the ground-station side and
orchestrates the pieces, each of which owns one thing: the settings (`settings`), the sensor and
link health (`health`), the modes' traits and transitions (`modes`), the failsafes (`failsafe`),
the pre-arm checks (`arming`), the estimator (`estimation`), the set points (`setpoints`), the
hover latch (`hover`), the closed-loop controller (`closed_loop`), the actuation path
(`actuation`), the mission supervisor (`supervisor`) and reporting (`reporting`). Vehicle time is
the frame's MCU time; nothing here reads a clock. docs/architecture.md walks one frame through.

A tick: estimate -> health -> failsafes (each acts once: warn, hold depth or surface) -> the
mission's targets in AUTO -> the mode's command (`closed_loop.mode_command`) -> the minimum-move
filter -> `PistonCommand`, and a `TickRecord` of everything that went into it. Each frame first
goes through the hardware checks (`hardware_checks`): vehicle time stays continuous across an
MCU reboot, which is reported, and a stuck sensor or a piston that does not follow becomes part
of the health. Disarmed, every piston is commanded out with no flag, so the vehicle floats
(DISARM_FLOAT 1; 0 HOLDs them for the bench), and disarming under water is refused unless forced
(docs/safety.md); once the runtime has asked for the shutdown HOLD (`request_hold`), the pistons
HOLD where they are.
Modes are entered here only (`_enter_mode`: targets to the measured depth, level, the controller
restarted, the hover latch opened, an active mission dropped unless kept for a pause, resume or
start); the mission supervisor and the failsafes return what should happen and this facade
does it. AUTO needs ALT_HOLD's sensors, an armed vehicle and a stored mission; ALT_HOLD asked
for in AUTO pauses the mission and AUTO asked for while paused resumes it (MAVSDK's way).
"""

from __future__ import annotations

import math

from autopilot.core.actuation import Actuation, Pilot, pilot_from_sticks, quad
from autopilot.core.arming import ArmingInputs, prearm_failures
from autopilot.core.closed_loop import MAX_CONTROL_DT_S, ClosedLoop, mode_command
from autopilot.core.control import ControlOutput
from autopilot.core.energy import PistonEnergy
from autopilot.core.estimation import (
    Estimate,
    EstimatorState,
    end_surface_fit,
    estimate_step,
    recapture_surface,
)
from autopilot.core.failsafe import FailsafeMonitor, failsafe_inputs, response_mode
from autopilot.core.guided_goto import GuidedGoto
from autopilot.core.hardware_checks import HardwareChecks
from autopilot.core.health import Health, McuLinkState, assess
from autopilot.core.hover import HoverLatch
from autopilot.core.mission_types import EndAction
from autopilot.core.modes import check_transition
from autopilot.core.origin import GlobalOrigin
from autopilot.core.params import FailsafeAction, ParamStore
from autopilot.core.position import Fix, FixVerdict
from autopilot.core.positioning import PositionKeeper
from autopilot.core.reporting import Snapshot, TickRecord, TickResult, record_of, status_of
from autopilot.core.setpoints import SetPoints, Targets, target_refusal
from autopilot.core.settings import Settings, SettingsCache
from autopilot.core.state import Decision, MissionItem, Mode, Severity, StatusText, VehicleStatus
from autopilot.core.supervisor import Completed, MissionSupervisor, Now, now_of
from autopilot.core.trim_learning import TrimLearner
from autopilot.link_contract import CommandFlags, PistonCommand, SensorFrame
from autopilot.model.vehicle import TrimOffsets, VehicleModel

__all__ = ["Autopilot", "TickRecord", "TickResult"]


class Autopilot:
    """The control core; implements `autopilot.core.api.VehicleApi`."""

    def __init__(self, vehicle: VehicleModel, params: ParamStore,
                 trim_learned_s: float = 0.0,
                 configured_offsets: TrimOffsets | None = None) -> None:
        """Build the core at boot: disarmed, MANUAL, no frame seen.

        Args:
            vehicle: the vehicle model the controllers and the piston model use (its trim
                offsets, a learned trim among them, are the trim learner's prior).
            params: the parameter store (its settings are re-read whenever it changes).
            trim_learned_s: steady time behind the vehicle's learned trim (s; 0: none).
            configured_offsets: the vehicle file's own trim offsets when `vehicle` flies a
                learned trim in their place (None: the vehicle's are the file's).
        """
        self._params = params
        self._vehicle = vehicle
        self._settings = SettingsCache(params, vehicle)
        self._estimator = EstimatorState()
        self._frame: SensorFrame | None = None
        self._link = McuLinkState()
        self._failsafes = FailsafeMonitor()
        self._hardware = HardwareChecks()
        self._mode = Mode.MANUAL
        self._armed = False
        self._hold_requested = False
        self._messages: list[StatusText] = []
        self._gcs_heartbeat_t_s: float | None = None
        self._pilot: Pilot = (0.0, 0.0, 0.5, 0.0)
        self._set_points = SetPoints()
        self._hover = HoverLatch()
        self._control = ClosedLoop(vehicle)
        self._actuation = Actuation(vehicle)
        self._mission = MissionSupervisor()
        self._positioning = PositionKeeper(params)
        self._guided = GuidedGoto()
        self._trim = TrimLearner(vehicle, trim_learned_s, configured_offsets)
        self._energy = PistonEnergy(vehicle)

    # ----------------------------------------------------------------- the tick

    def tick(self, frame: SensorFrame) -> TickResult:
        """One control step: the command answering `frame` (same tick) and the tick's record;
        the frame's time is the vehicle time."""
        settings = self._settings.current()
        frame, reboot = self._hardware.rebase(frame)
        if reboot is not None:
            self._messages.append(StatusText(Severity.WARNING, reboot.describe()))
        previous = self._estimator.estimate
        self._frame = frame
        self._link.frame_arrived()
        last = self._actuation.command
        self._estimator = estimate_step(
            settings.estimator, self._estimator, frame,
            None if last is None else last.target_mm, self._actuation.held,
        )
        estimate = self._estimator.estimate
        assert estimate is not None, "estimate_step always leaves an estimate"
        self._positioning.tick(estimate.t_s, estimate.depth_rate_m_s, estimate.roll_rad,
                               estimate.pitch_rad, estimate.yaw_rad)
        dt_s = 0.0 if previous is None else estimate.t_s - previous.t_s
        if not 0.0 <= dt_s <= MAX_CONTROL_DT_S:
            dt_s = 0.0
            self._control.restart()
        self._hardware.update(estimate.t_s, frame, last, stuck_s=settings.stuck_s,
                              follow=settings.follow)
        self._trim.update(settings.trim, estimate, settings.water_density_kg_m3, self._armed,
                          dt_s)
        self._energy.update(None if last is None else last.target_mm, self._actuation.held,
                            estimate.piston_mm, estimate.depth_m, settings.water_density_kg_m3,
                            dt_s)
        self._judge_failsafes(settings)
        if self._armed and self._mode is Mode.AUTO:
            self._mission_step(settings, estimate, dt_s)
        if self._armed and self._mode is Mode.GUIDED:
            self._guided_step(settings, estimate, dt_s)
        output: ControlOutput | None = None
        if self._hold_requested or not (self._armed or settings.disarm_float):
            wanted = self._actuation.hold_mm(estimate, settings.water_density_kg_m3)
            flags = CommandFlags.HOLD
        elif not self._armed:
            wanted = self._actuation.upper_mm.copy()  # disarmed, it floats
            flags = CommandFlags.NONE
        else:
            flags = CommandFlags.ARMED
            wanted, output = mode_command(
                self._mode, self._pilot, settings, estimate, dt_s, set_points=self._set_points,
                hover=self._hover, control=self._control, actuation=self._actuation)
        command = self._actuation.send(frame.tick, wanted, flags, settings.piston_deadband_mm)
        return TickResult(command, record_of(self._snapshot(), output, wanted))

    def _mission_step(self, settings: Settings, estimate: Estimate, dt_s: float) -> None:
        """One AUTO tick: the mission's targets become the controllers' targets."""
        now = self._now(estimate)
        assert now is not None, "a tick has an estimate"
        outcome = self._mission.step(now, dt_s, settings.limits)
        if not isinstance(outcome, Completed):
            self._set_points.targets = outcome.targets
            self._set_points.goal = outcome.goal
            return
        self._messages.append(outcome.message)
        if outcome.end_action is EndAction.HOLD_DEPTH and self._check_mode(Mode.ALT_HOLD).accepted:
            self._enter_mode(Mode.ALT_HOLD)
            self._set_points.targets = Targets(outcome.hold_depth_m, 0.0, 0.0)
        else:
            self._enter_mode(Mode.SURFACE)

    def _guided_step(self, settings: Settings, estimate: Estimate, dt_s: float) -> None:
        """One GUIDED tick with a position target: its yo's targets become the controllers'."""
        now = self._now(estimate)
        assert now is not None, "a tick has an estimate"
        steer = self._guided.step(now, dt_s, settings.limits)
        if steer is not None:
            self._set_points.targets = steer.targets

    # ----------------------------------------------------------------- health and failsafes

    def _health(self) -> Health:
        return assess(self._estimator.estimate, self._link.up, self._settings.current().freshness,
                      self._hardware.findings())

    def _judge_failsafes(self, settings: Settings) -> None:
        inputs = failsafe_inputs(self._estimator.estimate, self._frame, armed=self._armed,
                                 mode=self._mode, health=self._health(),
                                 gcs_heartbeat_t_s=self._gcs_heartbeat_t_s)
        events = self._failsafes.update(inputs, settings.failsafes)
        self._messages.extend(self._failsafes.repeats(inputs.t_s, settings.failsafes))
        for event in events:
            self._messages.append(event.message)
            if not event.triggered or not self._armed:
                continue
            if event.action >= FailsafeAction.HOLD_DEPTH:
                self._drop_mission("interrupted")
            mode = response_mode(event.action, self._mode)
            if mode is Mode.ALT_HOLD and not (decision := self._check_mode(mode)).accepted:
                self._messages.append(
                    StatusText(Severity.CRITICAL, f"{decision.reason}: surfacing instead"))
                mode = Mode.SURFACE
            if mode is not None:
                self._enter_mode(mode)

    def mcu_link_lost(self) -> None:
        """The runtime's wall-clock watchdog found the MCU link silent."""
        self._link.lost()
        self._judge_failsafes(self._settings.current())

    def mcu_link_restored(self) -> None:
        """The runtime's watchdog sees frames again (the next tick clears the failsafe)."""
        self._link.restored()

    def request_hold(self) -> None:
        """A clean shutdown: from the next tick on, every command tells the pistons to HOLD
        where they are (and the tick log records that command)."""
        self._hold_requested = True

    def hold_command(self) -> PistonCommand:
        """The command that holds the pistons where they are now (at the last frame's tick)."""
        command = self._actuation.command
        rho = self._settings.current().water_density_kg_m3
        target = self._actuation.hold_mm(self._estimator.estimate, rho)
        return PistonCommand(0 if command is None else command.tick, quad(target),
                             CommandFlags.HOLD)

    # ----------------------------------------------------------------- modes and the mission

    def _check_mode(self, mode: Mode) -> Decision:
        health = self._health()
        return check_transition(self._mode, mode, imu_healthy=health.imu_usable,
                                depth_healthy=health.depth_usable)

    def _enter_mode(self, mode: Mode, keep_mission: bool = False) -> None:
        """Change mode: targets to the measured depth, level; the controller restarted; the
        hover latch opened; an active mission dropped unless `keep_mission` (pause, resume,
        start)."""
        estimate = self._estimator.estimate
        if mode is not self._mode:
            if not keep_mission:
                self._drop_mission("stopped")
            self._guided.stop()
            depth_m = 0.0 if estimate is None else max(0.0, estimate.depth_m)
            self._set_points.targets = Targets(depth_m, 0.0, 0.0)
            self._control.restart()
            self._hover.reset()
        self._mode = mode

    def _drop_mission(self, how: str) -> None:
        message = self._mission.drop(how)
        if message is not None:
            self._messages.append(message)

    def _start(self, first: int) -> Decision:
        """Run the stored mission from `first` in AUTO (also from AUTO: a restart)."""
        decision = self._check_mode(Mode.AUTO)
        if not decision.accepted:
            return decision
        if not self._armed:
            return Decision(False, "AUTO: arm first")
        now = self._now(self._estimator.estimate)
        assert now is not None, "healthy sensors mean an estimate"
        refusal = self._positioning.refusal(self._mission.items)
        if refusal:
            return Decision(False, f"AUTO: {refusal}")
        decision, messages = self._mission.start(first, self._settings.current().mission, now,
                                                 self._positioning.origin())
        if decision.accepted:
            self._enter_mode(Mode.AUTO, keep_mission=True)
            self._messages.extend(messages)
        return decision

    # ----------------------------------------------------------------- reporting

    def _snapshot(self) -> Snapshot:
        settings = self._settings.current()
        return Snapshot(
            frame=self._frame, estimate=self._estimator.estimate,
            surface_pressure_pa=self._estimator.surface_pressure_pa, mode=self._mode,
            armed=self._armed, targets=self._set_points.targets,
            command=self._actuation.command, failsafes=self._failsafes.active(),
            failsafe_bits=self._failsafes.bits(),
            acting=bool(self._failsafes.acting(settings.failsafes)), health=self._health(),
            mission_current=self._mission.current, mission_paused=self._mission.paused,
            battery_empty_v=settings.battery_empty_v,
            battery_full_v=settings.battery_full_v, controller=int(settings.controller),
            hovering=self._hover.hovering, position=self._positioning.status(),
            trim=None if self._frame is None else self._trim.report(),
            piston_current_a=self._energy.current_a, piston_energy_j=self._energy.energy_j,
        )

    def _now(self, estimate: Estimate | None) -> Now | None:
        """The mission executor's view of the vehicle, with the position estimate."""
        return now_of(estimate, self._positioning.estimate())

    # ----------------------------------------------------------------- VehicleApi

    @property
    def params(self) -> ParamStore:
        """The parameter store."""
        return self._params

    @property
    def vehicle(self) -> VehicleModel:
        """The vehicle model the core flies."""
        return self._vehicle

    def status(self) -> VehicleStatus:
        """Snapshot after the latest tick or request."""
        return status_of(self._snapshot())

    @property
    def messages_pending(self) -> bool:
        """True while operator messages wait for `drain_messages` (the runtime then polls its
        ground-station endpoint at once, so a text is sent at the tick or request that made it,
        not at the next telemetry timer)."""
        return bool(self._messages)

    def drain_messages(self) -> list[StatusText]:
        """Operator messages produced since the last call."""
        messages, self._messages = self._messages, []
        return messages

    def notify(self, message: StatusText) -> None:
        """Queue an operator message from outside the core (the runtime's storage notices); it
        comes out of `drain_messages` in order with the core's own."""
        self._messages.append(message)

    def gcs_heartbeat(self) -> None:
        """A ground station's HEARTBEAT arrived (at the latest frame's vehicle time)."""
        estimate = self._estimator.estimate
        self._gcs_heartbeat_t_s = 0.0 if estimate is None else estimate.t_s

    def request_arm(self, arm: bool, force: bool) -> Decision:
        """Arm (after the pre-arm checks unless forced) or disarm; refused with the first
        failed check (each failure also goes out as a "PreArm: ..." STATUSTEXT). Disarming is
        refused under water or with the depth unknown unless forced (docs/safety.md)."""
        if not arm:
            refusal = None if force or not self._armed else self._disarm_refusal()
            if refusal is not None:
                self._messages.append(StatusText(Severity.WARNING, refusal))
                return Decision(False, refusal)
            if self._armed:
                self._armed = False
                learned = self._trim.conclude(self._settings.current().trim)
                if learned:
                    self._messages.append(StatusText(Severity.INFO, learned))
                self._messages.append(StatusText(Severity.INFO, "Disarmed"))
                self._drop_mission("stopped")
                if self._mode is Mode.AUTO:
                    fallback = self._check_mode(Mode.ALT_HOLD).accepted
                    self._enter_mode(Mode.ALT_HOLD if fallback else Mode.MANUAL)
            return Decision(True)
        if self._armed:
            return Decision(True)
        if not force:
            settings = self._settings.current()
            estimate = self._estimator.estimate
            inputs = ArmingInputs(
                health=self._health(),
                imu_calib=None if self._frame is None else self._frame.imu_calib,
                depth_m=math.nan if estimate is None else estimate.depth_m,
                acting_failsafes=tuple(f.name for f in self._failsafes.acting(settings.failsafes)),
            )
            failures = prearm_failures(inputs, settings.arming)
            if failures:
                texts = [f"PreArm: {failure}" for failure in failures]
                self._messages.extend(StatusText(Severity.CRITICAL, t) for t in texts)
                return Decision(False, texts[0])
        self._armed = True
        self._estimator = end_surface_fit(self._estimator)
        self._control.restart()
        self._messages.append(StatusText(Severity.INFO, "Armed"))
        return Decision(True)

    def _disarm_refusal(self) -> str | None:
        """Why disarming now is refused, or None. Disarmed, no failsafe acts any more: under
        water the way up is SURFACE, which keeps them watching."""
        estimate = self._estimator.estimate
        if estimate is None or not self._health().depth_usable:
            return "Disarm refused: depth unknown; SURFACE or force"
        if estimate.depth_m > self._settings.current().surface_depth_m:
            return f"Disarm refused: {estimate.depth_m:.1f} m deep; SURFACE or force"
        return None

    def request_mode(self, mode: Mode) -> Decision:
        """Change mode through the mode table; refused with the table's reason (also sent as a
        STATUSTEXT). AUTO starts the mission at the current item, or resumes a paused one;
        ALT_HOLD asked for in AUTO pauses the mission."""
        if mode is Mode.AUTO and self._mode is not Mode.AUTO:
            mission = self._mission
            decision = self.resume_mission() if mission.paused else self._start(
                mission.first_to_run())
        elif mode is Mode.ALT_HOLD and self._mode is Mode.AUTO:
            decision = self.pause_mission()
        else:
            decision = self._check_mode(mode)
            if decision.accepted:
                self._enter_mode(mode)
        if not decision.accepted:
            self._messages.append(StatusText(Severity.WARNING, f"Mode change refused: "
                                                               f"{decision.reason}"))
        return decision

    def set_guided_target(
        self,
        depth_m: float | None = None,
        roll_rad: float | None = None,
        pitch_rad: float | None = None,
    ) -> Decision:
        """Set live targets: all three in GUIDED, depth only in ALT_HOLD (depth in 0..MAX_DEPTH
        m, angles within ANGLE_MAX, rad); None leaves a target. Refused (nothing changed) with
        the reason."""
        refusal = target_refusal(self._mode, self._settings.current().limits, depth_m, roll_rad,
                                 pitch_rad)
        if refusal is not None:
            return Decision(False, refusal)
        if self._guided.stop():
            self._messages.append(StatusText(Severity.INFO, "Guided position target ended"))
        old = self._set_points.targets
        self._set_points.targets = Targets(
            old.depth_m if depth_m is None else depth_m,
            old.roll_rad if roll_rad is None else roll_rad,
            old.pitch_rad if pitch_rad is None else pitch_rad,
        )
        return Decision(True)

    def set_guided_position(self, north_m: float, east_m: float, depth_m: float | None = None,
                            radius_m: float = 0.0) -> Decision:
        """GUIDED: glide to (north_m, east_m) in the local frame and hold `depth_m` there
        (None: the depth target now) within `radius_m` (0: NAV_ACCEPT), as a positional
        NAV_LOITER_UNLIM would (`autopilot.core.guided_goto`); refused (nothing changed) with
        the reason outside GUIDED, without a position source, or with a depth outside
        0..MAX_DEPTH."""
        if self._mode is not Mode.GUIDED:
            return Decision(False, f"a position target needs GUIDED, not {self._mode.name}")
        if not (math.isfinite(north_m) and math.isfinite(east_m)):
            return Decision(False, "position target: x and y must be finite")
        if not (math.isfinite(radius_m) and radius_m >= 0.0):
            return Decision(False, f"position target: radius {radius_m} m must be >= 0")
        depth = self._set_points.targets.depth_m if depth_m is None else depth_m
        settings = self._settings.current()
        refusal = target_refusal(self._mode, settings.limits, depth, None, None)
        if refusal is not None:
            return Decision(False, refusal)
        if not self._positioning.has_source():
            return Decision(False, "no position source to navigate by (no external fix yet "
                                   "and NAV_DR_ENABLE is 0)")
        now = self._now(self._estimator.estimate)
        if now is None:
            return Decision(False, "no estimate yet")
        decision = self._guided.start(north_m, east_m, depth, radius_m, settings.mission, now,
                                      self._positioning.origin())
        if decision.accepted:
            self._messages.append(StatusText(
                Severity.INFO, f"Guided: to {north_m:.2f} N {east_m:.2f} E at {depth:.2f} m"))
        return decision

    def manual_control(self, x: float, y: float, z: float, r: float) -> None:
        """Pilot sticks: x pitch (forward = nose down), y roll (right = right down), z buoyancy
        (0..1, 0.5 neutral, 1 = up), r yaw (unused); clipped, and ignored unless finite."""
        sticks = pilot_from_sticks(x, y, z, r)
        if sticks is not None:
            self._pilot = sticks

    def recapture_surface_pressure(self) -> Decision:
        """Take the current pressure as the surface reference; refused unless at the surface."""
        estimate = self._estimator.estimate
        if estimate is None or not estimate.depth_valid:
            return Decision(False, "no valid pressure reading")
        settings = self._settings.current()
        if estimate.depth_m > settings.surface_depth_m:
            return Decision(False, f"not at the surface: depth {estimate.depth_m:.2f} m")
        self._estimator = recapture_surface(self._estimator, settings.water_density_kg_m3)
        if self._armed:
            self._estimator = end_surface_fit(self._estimator)
        self._messages.append(StatusText(
            Severity.INFO, f"Surface pressure {estimate.pressure_pa:.0f} Pa"
        ))
        return Decision(True)

    def mission_items(self) -> tuple[MissionItem, ...]:
        """The stored mission."""
        return self._mission.items

    def replace_mission(self, items: tuple[MissionItem, ...]) -> Decision:
        """Store a complete, validated mission in place of the old one (current item 0);
        refused while a mission runs or is paused."""
        return self._mission.replace(items)

    def set_mission_current(self, seq: int, reset_jumps: bool = False) -> Decision:
        """Make `seq` the current item; a running or paused mission jumps there (the item it
        was running is abandoned, not reached); `reset_jumps` refills the DO_JUMP counters."""
        return self._mission.set_current(seq, self._now(self._estimator.estimate), reset_jumps)

    def start_mission(self, first: int) -> Decision:
        """MISSION_START: run the stored mission in AUTO from item `first`, afresh, to its end
        (or its DO_JUMPs)."""
        return self._start(first)

    def pause_mission(self) -> Decision:
        """Hold the measured depth, level, in ALT_HOLD; the mission's clock stops. Accepted
        also when already paused; refused when no mission runs."""
        if self._mission.paused:
            return Decision(True)
        now = self._now(self._estimator.estimate)
        if not self._mission.active or self._mode is not Mode.AUTO or now is None:
            return Decision(False, "no mission running to pause")
        decision = self._check_mode(Mode.ALT_HOLD)
        if not decision.accepted:
            return decision
        message = self._mission.pause(now)
        self._enter_mode(Mode.ALT_HOLD, keep_mission=True)
        self._messages.append(message)
        return Decision(True)

    def resume_mission(self) -> Decision:
        """Back to AUTO from a pause, the paused item where it was."""
        now = self._now(self._estimator.estimate)
        if not self._mission.paused or now is None:
            return Decision(False, "no paused mission to resume")
        decision = self._check_mode(Mode.AUTO)
        if not decision.accepted:
            return decision
        self._enter_mode(Mode.AUTO, keep_mission=True)
        self._messages.append(self._mission.resume(now))
        return Decision(True)

    def mission_version(self) -> int:
        """Increases whenever the stored mission changes."""
        return self._mission.version

    def drain_items_reached(self) -> list[int]:
        """Items completed since the last call, in order, each once."""
        return self._mission.drain_reached()

    # ----------------------------------------------------------------- trim

    @property
    def trim(self) -> TrimLearner:
        """The trim learner (the runtime saves its learned trim when its version moves)."""
        return self._trim

    # ----------------------------------------------------------------- position

    def position_fix(self, fix: Fix) -> FixVerdict:
        """Fuse an external fix in the local frame, at its own vehicle time."""
        return self._positioning.add_fix(fix)

    def global_position_fix(self, t_s: float, lat_e7: int, lon_e7: int, alt_mm: int,
                            horizontal_sd_m: float) -> FixVerdict:
        """Fuse a GPS_INPUT fix (the first sets the global origin when there is none)."""
        return self._positioning.add_global_fix(t_s, lat_e7, lon_e7, alt_mm, horizontal_sd_m)

    def set_global_origin(self, origin: GlobalOrigin) -> Decision:
        """SET_GPS_GLOBAL_ORIGIN."""
        return self._positioning.set_origin(origin)
