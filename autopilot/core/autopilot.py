"""The control core: one `tick` per sensor frame turns it into one piston command.

`Autopilot` composes the estimator, the failsafe monitor, the mode table, the pre-arm checks and
the controllers, and implements `autopilot.core.api.VehicleApi` for the ground-station side.
Vehicle time is the frame's MCU time; nothing here reads a clock.

A tick: estimate -> failsafes (each acts once: warn, hold depth or surface) -> the mode's command
-> the minimum-move filter -> `PistonCommand` and a `TickRecord` of everything that went into it.

What each mode commands (armed; disarmed, the pistons HOLD where they are):

- MANUAL: u_OL + mixer @ pilot sticks (z: buoyancy, y: roll, x: pitch, each up to half the
  stroke), clipped to the stroke.
- STABILIZE: roll and pitch PIDs to stick targets (up to ANGLE_MAX), the buoyancy column
  straight from the pilot's z.
- ALT_HOLD: depth PID to the target (the depth at entry, then `set_guided_target`), level.
- GUIDED: depth, roll and pitch PIDs to targets set live (`set_guided_target`).
- AUTO: the same PIDs to the targets of the stored mission (`autopilot.core.mission`), which
  runs on vehicle time (the wiring: "AUTO" below).
- SURFACE: every piston to full extension, open loop (needs no sensor).

Every change into a closed-loop mode, every arm and every change of CTRL_TYPE re-initialises the
PIDs from the pistons' estimated positions (bumpless transfer).

Two minimum-move measures keep the slow, noisy pistons from dithering. Hovering: in ALT_HOLD,
GUIDED and AUTO, once depth and attitude have sat within half of HOVER_BAND / HOVER_ATT_BAND of
reached targets for HOVER_TIME, the pistons are held still and the PIDs rest; a target change,
or an error beyond the full band, resumes control from the PIDs' state before the hover (a glider's
drift-at-depth). Over 9 minutes at 0.58 m on the 5 % heavy plant this cuts piston travel from
about 60 to about 38 mm/min for an RMS depth error of 6 mm instead of 2.6 mm (HOVER_BAND 0 turns
it off). And the
command filter keeps the targets where they are until the controller wants some piston more than
PSTN_DEADBAND away (or at a stroke end); it is off by default, because with the RC board's own
0.3 mm deadband and backlash a coarser command only turns into a limit cycle (more travel).

AUTO. MISSION_START (from its first item) or a request for AUTO (from the current item, which is
how MAVSDK starts a mission) builds a `MissionExecutor` on the stored mission with the MIS_*
parameters of that moment; it needs the IMU and the depth sensor healthy, an armed vehicle and a
stored mission. Each armed AUTO tick, after the failsafes, steps it: its depth target becomes
the depth reference through `shape_depth_reference` (at most MAX_DEPTH), its roll and pitch are
clipped to ANGLE_MAX, MISSION_CURRENT follows its item and the items it completes are queued for
MISSION_ITEM_REACHED. At the end, "Mission complete" and MIS_END_ACTION: SURFACE, or ALT_HOLD at
the last depth target, level; MISSION_CURRENT then names one past the last item (MAVSDK's
"finished"). Pause (DO_PAUSE_CONTINUE 0, or ALT_HOLD asked for in AUTO, MAVSDK's pause) holds
the measured depth, level, in ALT_HOLD with the mission kept; resume (DO_PAUSE_CONTINUE 1, or
AUTO asked for while paused) goes on with the paused item. Every other way out of AUTO or of a
pause (a failsafe that holds depth or surfaces, another mode, disarming) drops the mission: it
never resumes by itself, and the next start builds a fresh executor at the item it stopped in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from autopilot.core.arming import ArmingInputs, prearm_failures
from autopilot.core.control import (
    WRENCH_ROWS,
    Allocation,
    ControllerState,
    ControlOutput,
    DepthProfile,
    FloatArray,
    PidGains,
    PidTerms,
    Targets,
    controller_bumpless,
    controller_step,
    profile_step,
    slew_step,
)
from autopilot.core.estimation import (
    Estimate,
    EstimatorConfig,
    EstimatorState,
    estimate_step,
    recapture_surface,
)
from autopilot.core.failsafe import ACTION_PARAM, FailsafeEvent, FailsafeInputs, FailsafeMonitor
from autopilot.core.mission import (
    EndAction,
    Measured,
    MissionConfig,
    MissionExecutor,
    MissionTargets,
    shape_depth_reference,
)
from autopilot.core.modes import check_transition
from autopilot.core.params import ControllerType, FailsafeAction, ParamStore
from autopilot.core.state import (
    CommandFlags,
    Decision,
    MissionItem,
    Mode,
    PistonCommand,
    Quad,
    SensorFrame,
    Severity,
    StatusText,
    SystemState,
    VehicleStatus,
)
from autopilot.errors import MissionError
from autopilot.model.allocation import (
    AllocationWeights,
    allocation_matrix,
    hover_bias_g0,
    stroke_limits_mm,
    trim_pinv,
)
from autopilot.model.hydrostatics import restoring_wrench
from autopilot.model.vehicle import VehicleModel

CLOSED_LOOP_MODES: frozenset[Mode] = frozenset(
    {Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO}
)
DEPTH_TARGET_MODES: frozenset[Mode] = frozenset({Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO})
HOVER_MODES: frozenset[Mode] = frozenset({Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO})
MAX_CONTROL_DT_S = 0.5  # a longer gap between frames re-initialises the PIDs
_NAN4: Quad = (math.nan, math.nan, math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class TickRecord:
    """Everything one tick used and decided, flat, for the per-tick log (units in the names).

    Angles in rad, depth positive down, pistons FL, BL, BR, FR in mm, wrench rows Z (N, down),
    K and M (N m); targets NaN when the mode has none; PID terms in mm of their mixer column.
    """

    t_s: float
    tick: int
    pressure_pa: float
    temperature_c: float
    quat_w: float
    quat_x: float
    quat_y: float
    quat_z: float
    rate_p_rad_s: float
    rate_q_rad_s: float
    rate_r_rad_s: float
    calib_sys: int
    calib_gyro: int
    calib_accel: int
    calib_mag: int
    meas_fl_mm: float
    meas_bl_mm: float
    meas_br_mm: float
    meas_fr_mm: float
    battery_v: float
    leak: int
    mcu_status: int
    depth_m: float
    depth_rate_m_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    est_fl_mm: float
    est_bl_mm: float
    est_br_mm: float
    est_fr_mm: float
    surface_pressure_pa: float
    depth_valid: int
    imu_valid: int
    target_depth_m: float
    target_roll_rad: float
    target_pitch_rad: float
    depth_p_mm: float
    depth_i_mm: float
    depth_d_mm: float
    depth_out_mm: float
    roll_p_mm: float
    roll_i_mm: float
    roll_d_mm: float
    roll_out_mm: float
    pitch_p_mm: float
    pitch_i_mm: float
    pitch_d_mm: float
    pitch_out_mm: float
    want_z_n: float
    want_k_nm: float
    want_m_nm: float
    got_z_n: float
    got_k_nm: float
    got_m_nm: float
    blocked_depth: int
    blocked_roll: int
    blocked_pitch: int
    alloc_fl_mm: float
    alloc_bl_mm: float
    alloc_br_mm: float
    alloc_fr_mm: float
    cmd_fl_mm: float
    cmd_bl_mm: float
    cmd_br_mm: float
    cmd_fr_mm: float
    cmd_flags: int
    mode: int
    armed: int
    failsafe_bits: int
    ctrl_type: int
    hovering: int
    mission_seq: int

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        """Field names in row order (the CSV header)."""
        return tuple(f.name for f in fields(cls))

    def row(self) -> tuple[float | int, ...]:
        """Field values in `columns()` order."""
        return tuple(getattr(self, name) for name in self.columns())


@dataclass(frozen=True, slots=True)
class TickResult:
    """One tick's command and its record."""

    command: PistonCommand
    record: TickRecord


_IDLE_TERMS = PidTerms(0.0, 0.0, 0.0, 0.0)


class Autopilot:
    """The control core; implements `autopilot.core.api.VehicleApi`."""

    def __init__(self, vehicle: VehicleModel, params: ParamStore) -> None:
        """Build the core at boot: disarmed, MANUAL, no frame seen.

        Args:
            vehicle: the vehicle model the controllers and the piston model use.
            params: the parameter store (the core reads it every tick).
        """
        self._vehicle = vehicle
        self._params = params
        self._lower_mm, self._upper_mm = stroke_limits_mm(vehicle)
        self._estimator = EstimatorState()
        self._failsafes = FailsafeMonitor()
        self._mode = Mode.MANUAL
        self._armed = False
        self._frames_seen = False
        self._link_lost = False
        self._messages: list[StatusText] = []
        self._gcs_heartbeat_t_s: float | None = None
        self._targets = Targets(0.0, 0.0, 0.0)
        self._profile = DepthProfile(0.0, 0.0)
        self._attitude_sp = (0.0, 0.0)
        self._attitude_sp_rate = (0.0, 0.0)
        self._pilot = (0.0, 0.0, 0.5, 0.0)
        self._controller = ControllerState()
        self._controller_kind: ControllerType | None = None
        self._reinit_controller = True
        self._hover: Targets | None = None
        self._settled_since_s: float | None = None
        self._sent_mm: FloatArray | None = None
        self._command: PistonCommand | None = None
        self._allocation_rho: float | None = None
        self._allocation: Allocation | None = None
        self._feed_forward_key: tuple[float, float, float] | None = None
        self._feed_forward = np.zeros(3)
        self._mission: tuple[MissionItem, ...] = ()
        self._mission_current = 0
        self._mission_version = 0
        self._executor: MissionExecutor | None = None
        self._reference_m = 0.0
        self._reached: list[int] = []
        self._frame: SensorFrame | None = None
        self._status = self._build_status(None, None)

    # ----------------------------------------------------------------- the tick

    def tick(self, frame: SensorFrame) -> TickResult:
        """One control step on one sensor frame.

        Args:
            frame: the MCU's sensor frame; its time is the vehicle time.

        Returns:
            The command answering this frame (same tick) and the tick's record.
        """
        previous = self._estimator.estimate
        self._frames_seen = True
        self._link_lost = False
        held = self._command is not None and bool(self._command.flags & CommandFlags.HOLD)
        last_mm = None if self._command is None else self._command.target_mm
        self._estimator = estimate_step(
            self._estimator_config(), self._estimator, frame, last_mm, held
        )
        estimate = self._estimator.estimate
        assert estimate is not None, "estimate_step always leaves an estimate"
        dt_s = 0.0 if previous is None else estimate.t_s - previous.t_s
        if not 0.0 <= dt_s <= MAX_CONTROL_DT_S:
            dt_s = 0.0
            self._reinit_controller = True
        for event in self._failsafes.update(self._failsafe_inputs(estimate, frame), self._params):
            self._apply_failsafe(event)
        if self._armed and self._mode is Mode.AUTO:
            self._mission_step(estimate, dt_s)

        output: ControlOutput | None = None
        if not self._armed:
            wanted = self._hold_position(estimate)
            flags = CommandFlags.HOLD
        else:
            flags = CommandFlags.ARMED
            wanted, output = self._armed_command(estimate, dt_s)
        sent = self._minimum_move(wanted, flags)
        command = PistonCommand(frame.tick, _quad(sent), flags)
        self._command = command
        self._status = self._build_status(frame, estimate)
        record = self._record(frame, estimate, output, wanted, command)
        return TickResult(command, record)

    def _armed_command(
        self, estimate: Estimate, dt_s: float
    ) -> tuple[FloatArray, ControlOutput | None]:
        allocation = self._current_allocation()
        x, y, z, _ = self._pilot
        half_mm = 0.5 * float(np.max(self._upper_mm - self._lower_mm))
        buoyancy_mm = -(z - 0.5) * 2.0 * half_mm
        if self._mode is Mode.SURFACE:
            return self._upper_mm.copy(), None
        if self._mode is Mode.MANUAL:
            sticks = np.array([buoyancy_mm, y * half_mm, -x * half_mm])
            stroke = allocation.trim_mm + allocation.mixer @ sticks
            return np.clip(stroke, self._lower_mm, self._upper_mm), None
        angle_max_rad = math.radians(self._params.value("ANGLE_MAX"))
        if self._mode is Mode.STABILIZE:
            self._targets = Targets(estimate.depth_m, y * angle_max_rad, -x * angle_max_rad)
        kind = ControllerType(int(self._params.value("CTRL_TYPE")))
        if kind is not self._controller_kind:
            self._controller_kind = kind
            self._reinit_controller = True
        if self._hover is not None:
            if not self._hover_holds(estimate):
                self._hover = None
            elif self._sent_mm is not None:
                return self._sent_mm.copy(), None
        gains = self._gains()
        measured = Targets(estimate.depth_m, estimate.roll_rad, estimate.pitch_rad)
        if self._reinit_controller:
            speed_max = self._params.value("DEPTH_SPEED_MAX")
            self._profile = DepthProfile(
                estimate.depth_m, max(-speed_max, min(speed_max, estimate.depth_rate_m_s))
            )
            self._attitude_sp = (estimate.roll_rad, estimate.pitch_rad)
            self._attitude_sp_rate = (0.0, 0.0)
        else:
            self._advance_set_points(dt_s)
        feed_forward = self._current_feed_forward(allocation)
        rates = _measured_rates(estimate)
        planned = Targets(self._profile.rate_m_s, *self._attitude_sp_rate)
        if self._reinit_controller:
            start_mm = np.array(estimate.piston_mm)
            if self._command is not None:
                start_mm = np.where(np.isnan(start_mm), self._command.target_mm, start_mm)
            start_mm = np.where(np.isnan(start_mm), allocation.trim_mm, start_mm)
            self._controller = controller_bumpless(
                kind, allocation, gains, self._set_points(), measured, feed_forward, start_mm,
                rates, planned,
            )
            self._reinit_controller = False
        depth_override = buoyancy_mm if self._mode is Mode.STABILIZE else None
        output, self._controller = controller_step(
            kind, allocation, gains, self._weights(), self._controller, self._set_points(),
            measured, feed_forward, dt_s, depth_override, rates, planned,
        )
        self._consider_hover(estimate)
        return output.stroke_mm, output

    def _errors(self, estimate: Estimate) -> tuple[float, float]:
        """|depth error| (m) and the larger |roll or pitch error| (deg) against the targets."""
        targets = self._targets
        attitude_rad = max(abs(estimate.roll_rad - targets.roll_rad),
                           abs(estimate.pitch_rad - targets.pitch_rad))
        return abs(estimate.depth_m - targets.depth_m), math.degrees(attitude_rad)

    def _consider_hover(self, estimate: Estimate) -> None:
        """Start hovering (the pistons held still, no control) once depth and attitude have
        been within half their HOVER bands of reached targets for HOVER_TIME, drifting too
        slowly to cross a whole band in that time: a glider's quiet drift-at-depth."""
        value = self._params.value
        band_m, band_deg, time_s = value("HOVER_BAND"), value("HOVER_ATT_BAND"), value("HOVER_TIME")
        depth_error, attitude_error = self._errors(estimate)
        settled = (
            band_m > 0.0
            and self._mode in HOVER_MODES
            and self._set_points() == self._targets
            and depth_error < band_m / 2.0
            and attitude_error < band_deg / 2.0
            and abs(estimate.depth_rate_m_s) * time_s < band_m
        )
        if not settled:
            self._settled_since_s = None
        elif self._settled_since_s is None:
            self._settled_since_s = estimate.t_s
        elif estimate.t_s - self._settled_since_s >= time_s:
            self._hover = self._targets
            self._settled_since_s = None

    def _hover_holds(self, estimate: Estimate) -> bool:
        """Hovering goes on while the targets stay and depth and attitude stay in their bands."""
        depth_error, attitude_error = self._errors(estimate)
        return (
            self._hover == self._targets
            and self._params.value("HOVER_BAND") > 0.0
            and depth_error <= self._params.value("HOVER_BAND")
            and attitude_error <= self._params.value("HOVER_ATT_BAND")
        )

    def _advance_set_points(self, dt_s: float) -> None:
        """Move the set points the PIDs track towards the requested targets: depth along the
        speed- and acceleration-limited profile, roll and pitch at ANGLE_RATE_MAX (a rate the
        pistons can follow, so that neither controller overshoots waiting for them)."""
        value = self._params.value
        self._profile = profile_step(
            self._profile, self._targets.depth_m, dt_s, value("DEPTH_SPEED_MAX"),
            value("DEPTH_ACCEL_MAX"),
        )
        rate_max = math.radians(value("ANGLE_RATE_MAX"))
        roll, roll_rate = slew_step(self._attitude_sp[0], self._targets.roll_rad, dt_s, rate_max)
        pitch, pitch_rate = slew_step(
            self._attitude_sp[1], self._targets.pitch_rad, dt_s, rate_max
        )
        self._attitude_sp = (roll, pitch)
        self._attitude_sp_rate = (roll_rate, pitch_rate)

    def _set_points(self) -> Targets:
        """The set points the PIDs track this tick."""
        return Targets(self._profile.depth_m, *self._attitude_sp)

    def _minimum_move(self, wanted_mm: FloatArray, flags: CommandFlags) -> FloatArray:
        """Keep the targets sent last until some piston is wanted more than PSTN_DEADBAND away
        from its target (or at a stroke end it is not at); then move all four together, so
        that the allocation's balance between them is kept. A HOLD command always carries the
        wanted (current) positions."""
        if self._sent_mm is None or flags & CommandFlags.HOLD:
            self._sent_mm = wanted_mm.copy()
            return self._sent_mm.copy()
        deadband_mm = self._params.value("PSTN_DEADBAND")
        at_end = (wanted_mm <= self._lower_mm) | (wanted_mm >= self._upper_mm)
        if np.any(np.abs(wanted_mm - self._sent_mm) > deadband_mm) or np.any(
            at_end & (wanted_mm != self._sent_mm)
        ):
            self._sent_mm = wanted_mm.copy()
        return self._sent_mm.copy()

    def _hold_position(self, estimate: Estimate) -> FloatArray:
        """Where the pistons are, as a command: measured (clipped to the stroke, since a
        potentiometer at an end stop reads a little past it), else the last command, else trim."""
        known = np.array(estimate.piston_mm)
        if self._command is not None:
            known = np.where(np.isnan(known), self._command.target_mm, known)
        known = np.where(np.isnan(known), self._current_allocation().trim_mm, known)
        clipped: FloatArray = np.clip(known, self._lower_mm, self._upper_mm)
        return clipped

    # ----------------------------------------------------------------- model and parameters

    def _estimator_config(self) -> EstimatorConfig:
        value = self._params.value
        return EstimatorConfig(
            rho_kg_m3=value("WATER_DENSITY"),
            vz_time_constant_s=value("EST_VZ_TC"),
            depth_rate_limit_m_s=value("FS_DEPTH_RATE"),
            depth_timeout_s=value("FS_DEPTH_TIMEOUT"),
            piston_speed_mm_s=self._vehicle.actuator.speed_no_load_mm_s,
        )

    def _current_allocation(self) -> Allocation:
        rho = self._params.value("WATER_DENSITY")
        if self._allocation is None or rho != self._allocation_rho:
            self._allocation = Allocation.build(
                allocation_matrix(self._vehicle, rho),
                hover_bias_g0(self._vehicle, rho),
                trim_pinv(self._vehicle, rho),
                self._lower_mm,
                self._upper_mm,
            )
            self._allocation_rho = rho
            self._feed_forward_key = None
        return self._allocation

    def _current_feed_forward(self, allocation: Allocation) -> FloatArray:
        """Wrench rows Z, K, M that cancel the change of the restoring wrench between level and
        the attitude set point, at the trim stroke (what holding that attitude takes)."""
        rho = self._params.value("WATER_DENSITY")
        key = (rho, *self._attitude_sp)
        if key != self._feed_forward_key:
            trim = list(allocation.trim_mm)
            tilted = restoring_wrench(self._vehicle, trim, rho, key[1], key[2])
            level = restoring_wrench(self._vehicle, trim, rho, 0.0, 0.0)
            self._feed_forward = -(tilted - level)[list(WRENCH_ROWS)]
            self._feed_forward_key = key
        return self._feed_forward

    def _gains(self) -> tuple[PidGains, PidGains, PidGains]:
        value = self._params.value
        gains = [
            PidGains(value(f"{axis}_P"), value(f"{axis}_I"), value(f"{axis}_D"),
                     value(f"{axis}_IMAX"), value(f"{axis}_FLTD"), deadband)
            for axis, deadband in (("DEPTH", value("DEPTH_DEADBAND")), ("ROLL", 0.0),
                                   ("PITCH", 0.0))
        ]
        return (gains[0], gains[1], gains[2])

    def _weights(self) -> AllocationWeights:
        value = self._params.value
        return AllocationWeights(
            heave=value("ALLOC_W_HEAVE"), roll=value("ALLOC_W_ROLL"),
            pitch=value("ALLOC_W_PITCH"),
        )

    # ----------------------------------------------------------------- failsafes

    def _failsafe_inputs(
        self, estimate: Estimate | None, frame: SensorFrame | None
    ) -> FailsafeInputs:
        leak = False if frame is None else frame.leak
        battery_v = math.nan if frame is None else frame.battery_v
        if estimate is None:
            return FailsafeInputs(
                0.0, self._armed, self._mode, self._mcu_link_up(), math.inf, math.inf,
                0.0, 0.0, 0.0, False, False, math.nan, self._gcs_heartbeat_t_s,
            )
        return FailsafeInputs(
            estimate.t_s, self._armed, self._mode, self._mcu_link_up(), estimate.depth_age_s,
            estimate.imu_age_s, estimate.depth_m, estimate.roll_rad, estimate.pitch_rad,
            estimate.imu_valid, leak, battery_v, self._gcs_heartbeat_t_s,
        )

    def _apply_failsafe(self, event: FailsafeEvent) -> None:
        self._messages.append(event.message)
        if not event.triggered or not self._armed:
            return
        if event.action >= FailsafeAction.HOLD_DEPTH:
            self._drop_mission("interrupted")
        if event.action is FailsafeAction.SURFACE and self._mode is not Mode.SURFACE:
            self._enter_mode(Mode.SURFACE)
        elif event.action is FailsafeAction.HOLD_DEPTH and self._mode not in (
            Mode.SURFACE, Mode.ALT_HOLD
        ):
            decision = self._check_mode(Mode.ALT_HOLD)
            if decision.accepted:
                self._enter_mode(Mode.ALT_HOLD)
            else:
                self._messages.append(
                    StatusText(Severity.CRITICAL, f"{decision.reason}: surfacing instead")
                )
                self._enter_mode(Mode.SURFACE)

    def _acting_failsafes(self) -> tuple[str, ...]:
        names = []
        for failsafe in self._failsafes.active():
            param = ACTION_PARAM[failsafe]
            if self._params.value(param) >= FailsafeAction.HOLD_DEPTH:
                names.append(failsafe.name)
        return tuple(names)

    def mcu_link_lost(self) -> None:
        """The runtime's wall-clock watchdog found the MCU link silent."""
        self._link_lost = True
        for event in self._failsafes.update(
            self._failsafe_inputs(self._estimator.estimate, self._frame), self._params
        ):
            self._apply_failsafe(event)
        self._status = self._rebuild_status()

    def mcu_link_restored(self) -> None:
        """The runtime's watchdog sees frames again (the next tick clears the failsafe)."""
        self._link_lost = False
        self._status = self._rebuild_status()

    def _mcu_link_up(self) -> bool:
        return self._frames_seen and not self._link_lost

    def hold_command(self) -> PistonCommand:
        """The command for a clean shutdown: hold the pistons where they are."""
        estimate = self._estimator.estimate
        tick = 0 if self._command is None else self._command.tick
        if estimate is None:
            target = self._current_allocation().trim_mm
        else:
            target = self._hold_position(estimate)
        return PistonCommand(tick, _quad(target), CommandFlags.HOLD)

    # ----------------------------------------------------------------- modes and arming

    def _check_mode(self, mode: Mode) -> Decision:
        return check_transition(
            self._mode, mode, imu_healthy=self._imu_healthy(), depth_healthy=self._depth_healthy()
        )

    def _enter_mode(self, mode: Mode, keep_mission: bool = False) -> None:
        """Change mode: targets to the measured depth, level; PIDs re-initialised; a running
        or paused mission dropped unless `keep_mission` (pause and resume)."""
        estimate = self._estimator.estimate
        if mode is not self._mode:
            if not keep_mission:
                self._drop_mission("stopped")
            depth_m = 0.0 if estimate is None else max(0.0, estimate.depth_m)
            self._targets = Targets(depth_m, 0.0, 0.0)
            self._reinit_controller = True
            self._hover = None
            self._settled_since_s = None
        self._mode = mode
        self._status = self._rebuild_status()

    def _imu_healthy(self) -> bool:
        estimate = self._estimator.estimate
        return estimate is not None and estimate.imu_age_s <= self._params.value("FS_IMU_TIMEOUT")

    def _depth_healthy(self) -> bool:
        estimate = self._estimator.estimate
        timeout_s = self._params.value("FS_DEPTH_TIMEOUT")
        return estimate is not None and estimate.depth_age_s <= timeout_s

    # ----------------------------------------------------------------- VehicleApi

    @property
    def params(self) -> ParamStore:
        """The parameter store."""
        return self._params

    def status(self) -> VehicleStatus:
        """Snapshot after the latest tick (or request)."""
        return self._status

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
        """Arm (after the pre-arm checks unless forced) or disarm.

        Args:
            arm: True to arm, False to disarm.
            force: skip the pre-arm checks.

        Returns:
            Accepted, or refused with the first failed check (each failure also goes out as a
            "PreArm: ..." STATUSTEXT).
        """
        if not arm:
            if self._armed:
                self._armed = False
                self._messages.append(StatusText(Severity.INFO, "Disarmed"))
                self._drop_mission("stopped")
                if self._mode is Mode.AUTO:
                    fallback = self._check_mode(Mode.ALT_HOLD).accepted
                    self._enter_mode(Mode.ALT_HOLD if fallback else Mode.MANUAL)
            self._status = self._rebuild_status()
            return Decision(True)
        if self._armed:
            return Decision(True)
        if not force:
            estimate = self._estimator.estimate
            inputs = ArmingInputs(
                mcu_link_up=self._mcu_link_up(),
                depth_age_s=math.inf if estimate is None else estimate.depth_age_s,
                imu_age_s=math.inf if estimate is None else estimate.imu_age_s,
                imu_calib=self._status.imu_calib,
                depth_m=math.nan if estimate is None else estimate.depth_m,
                acting_failsafes=self._acting_failsafes(),
            )
            failures = prearm_failures(inputs, self._params)
            if failures:
                texts = [f"PreArm: {failure}" for failure in failures]
                self._messages.extend(StatusText(Severity.CRITICAL, t) for t in texts)
                return Decision(False, texts[0])
        self._armed = True
        self._reinit_controller = True
        self._messages.append(StatusText(Severity.INFO, "Armed"))
        self._status = self._rebuild_status()
        return Decision(True)

    def request_mode(self, mode: Mode) -> Decision:
        """Change mode through the mode table.

        Args:
            mode: the requested mode.

        Returns:
            Accepted, or refused with the table's reason (also sent as a STATUSTEXT). AUTO
            starts the mission at the current item, or resumes a paused one; ALT_HOLD asked for
            in AUTO pauses the mission.
        """
        if mode is Mode.AUTO and self._mode is not Mode.AUTO:
            first = self._mission_current if self._mission_current < len(self._mission) else 0
            decision = self.resume_mission() if self._paused() else self._start(first)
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
        """Set live targets: all three in GUIDED, depth only in ALT_HOLD.

        Args:
            depth_m: target depth, m, 0..MAX_DEPTH; None leaves it.
            roll_rad: target roll, rad, within ANGLE_MAX; None leaves it.
            pitch_rad: target pitch, rad, within ANGLE_MAX; None leaves it.

        Returns:
            Accepted, or refused (nothing changed) with the reason.
        """
        if self._mode not in (Mode.GUIDED, Mode.ALT_HOLD):
            return Decision(False, f"targets need GUIDED or ALT_HOLD, not {self._mode.name}")
        if self._mode is Mode.ALT_HOLD and (roll_rad is not None or pitch_rad is not None):
            return Decision(False, "ALT_HOLD takes a depth target only; use GUIDED")
        max_depth_m = self._params.value("MAX_DEPTH")
        if depth_m is not None and not 0.0 <= depth_m <= max_depth_m:
            return Decision(False, f"depth {depth_m} m outside 0..{max_depth_m:g} m")
        angle_max_deg = self._params.value("ANGLE_MAX")
        for name, angle in (("roll", roll_rad), ("pitch", pitch_rad)):
            if angle is not None and not abs(math.degrees(angle)) <= angle_max_deg:
                return Decision(False, f"{name} {angle} rad beyond ANGLE_MAX {angle_max_deg:g} deg")
        old = self._targets
        self._targets = Targets(
            old.depth_m if depth_m is None else depth_m,
            old.roll_rad if roll_rad is None else roll_rad,
            old.pitch_rad if pitch_rad is None else pitch_rad,
        )
        self._status = self._rebuild_status()
        return Decision(True)

    def manual_control(self, x: float, y: float, z: float, r: float) -> None:
        """Pilot sticks: x pitch (forward = nose down), y roll (right = right down), z buoyancy
        (0..1, 0.5 neutral, 1 = up), r yaw (unused). Non-finite axes are ignored; the rest are
        clipped to their ranges."""
        axes = (x, y, z, r)
        if not all(math.isfinite(a) for a in axes):
            return
        self._pilot = (
            max(-1.0, min(1.0, x)), max(-1.0, min(1.0, y)), max(0.0, min(1.0, z)),
            max(-1.0, min(1.0, r)),
        )

    def recapture_surface_pressure(self) -> Decision:
        """Take the current pressure as the surface reference; refused unless at the surface."""
        estimate = self._estimator.estimate
        if estimate is None or not estimate.depth_valid:
            return Decision(False, "no valid pressure reading")
        surface_m = self._params.value("SURFACE_DEPTH")
        if estimate.depth_m > surface_m:
            return Decision(False, f"not at the surface: depth {estimate.depth_m:.2f} m")
        self._estimator = recapture_surface(self._estimator, self._params.value("WATER_DENSITY"))
        self._messages.append(StatusText(
            Severity.INFO, f"Surface pressure {estimate.pressure_pa:.0f} Pa"
        ))
        self._status = self._rebuild_status()
        return Decision(True)

    def mission_items(self) -> tuple[MissionItem, ...]:
        """The stored mission."""
        return self._mission

    def replace_mission(self, items: tuple[MissionItem, ...]) -> Decision:
        """Store a complete, validated mission in place of the old one (current item 0);
        refused while a mission runs or is paused (the executor has the old one)."""
        if self._executor is not None:
            return Decision(False, "mission running: leave AUTO before replacing it")
        self._mission = tuple(items)
        self._mission_current = 0
        self._mission_version += 1
        self._status = self._rebuild_status()
        return Decision(True)

    def set_mission_current(self, seq: int, reset_jumps: bool = False) -> Decision:
        """Make `seq` the current item; a running or paused mission jumps there (the item it
        was running is abandoned, not reached).

        Args:
            seq: the item.
            reset_jumps: refill every DO_JUMP counter (only a running mission has them).

        Returns:
            Accepted, or refused when there is no such item.
        """
        if not 0 <= seq < len(self._mission):
            return Decision(False, f"no mission item {seq} (mission has {len(self._mission)})")
        measured = self._measured()
        if self._executor is not None and measured is not None:
            self._executor.jump_to(seq, measured.t_s, measured.state, reset_jumps=reset_jumps)
        self._mission_current = seq
        self._status = self._rebuild_status()
        return Decision(True)

    def start_mission(self, first: int, last: int) -> Decision:
        """MISSION_START: run the stored mission in AUTO from item `first`, afresh.

        Args:
            first: the first item to run.
            last: not used: a mission runs to its end (or its DO_JUMPs).

        Returns:
            Accepted, or refused with the reason (sensors, disarmed, no mission, no such item).
        """
        return self._start(first)

    def pause_mission(self) -> Decision:
        """Hold the measured depth, level, in ALT_HOLD; the mission's clock stops.

        Returns:
            Accepted (also when already paused), or refused when no mission runs.
        """
        if self._paused():
            return Decision(True)
        measured = self._measured()
        if self._executor is None or self._mode is not Mode.AUTO or measured is None:
            return Decision(False, "no mission running to pause")
        decision = self._check_mode(Mode.ALT_HOLD)
        if not decision.accepted:
            return decision
        executor = self._executor
        executor.pause(measured.t_s, measured.state)
        self._enter_mode(Mode.ALT_HOLD, keep_mission=True)
        self._messages.append(StatusText(Severity.INFO, f"Mission paused at item "
                                                        f"{executor.current_seq}"))
        return Decision(True)

    def resume_mission(self) -> Decision:
        """Back to AUTO from a pause, the paused item where it was.

        Returns:
            Accepted, or refused when nothing is paused or AUTO cannot be entered.
        """
        executor = self._executor
        measured = self._measured()
        if not self._paused() or executor is None or measured is None:
            return Decision(False, "no paused mission to resume")
        decision = self._check_mode(Mode.AUTO)
        if not decision.accepted:
            return decision
        self._enter_mode(Mode.AUTO, keep_mission=True)
        executor.resume(measured.t_s)
        self._reference_m = max(0.0, measured.state.depth_m)
        self._messages.append(StatusText(Severity.INFO, f"Mission resumed at item "
                                                        f"{executor.current_seq}"))
        return Decision(True)

    def mission_version(self) -> int:
        """Increases whenever the stored mission changes."""
        return self._mission_version

    def drain_items_reached(self) -> list[int]:
        """Items completed since the last call, in order, each once."""
        reached, self._reached = self._reached, []
        return reached

    # ----------------------------------------------------------------- AUTO

    def _paused(self) -> bool:
        return self._executor is not None and self._executor.paused

    def _measured(self) -> _Now | None:
        """The executor's view of the vehicle now, or None before the first frame."""
        estimate = self._estimator.estimate
        return None if estimate is None else _Now(estimate.t_s, _measured_state(estimate))

    def _mission_config(self) -> MissionConfig:
        value = self._params.value
        speed_m_s = value("MIS_VSPD_MAX")
        return MissionConfig(
            depth_acceptance_m=value("MIS_DEPTH_ACC"),
            yaw_acceptance_rad=math.radians(value("MIS_YAW_ACC")),
            max_vertical_speed_m_s=speed_m_s if speed_m_s > 0.0 else None,
            yaw_pitch_rad=math.radians(value("MIS_YAW_PITCH")),
            yaw_roll_rad=math.radians(value("MIS_YAW_ROLL")),
            yaw_settle_s=value("MIS_YAW_SETTLE"),
            yaw_gain=value("MIS_YAW_GAIN"),
            end_action=EndAction(int(value("MIS_END_ACTION"))),
        )

    def _start(self, first: int) -> Decision:
        """Build a fresh executor at `first` and enter AUTO (also from AUTO: a restart)."""
        decision = self._check_mode(Mode.AUTO)
        if not decision.accepted:
            return decision
        if not self._armed:
            return Decision(False, "AUTO: arm first")
        if not self._mission:
            return Decision(False, "AUTO: no mission stored")
        measured = self._measured()
        assert measured is not None, "healthy sensors mean an estimate"
        try:
            executor = MissionExecutor(self._mission, self._mission_config(), start_seq=first,
                                       now=measured.t_s, measured=measured.state)
        except MissionError as err:
            return Decision(False, f"AUTO: {err}")
        self._drop_mission("stopped")
        self._enter_mode(Mode.AUTO)
        self._executor = executor
        self._reference_m = max(0.0, measured.state.depth_m)
        self._mission_current = executor.current_seq
        self._messages.append(StatusText(Severity.INFO, f"Mission started at item {first}"))
        self._status = self._rebuild_status()
        return Decision(True)

    def _drop_mission(self, how: str) -> None:
        """Forget the running or paused mission ("Mission <how> at item N"); it never
        resumes by itself."""
        if self._executor is None:
            return
        self._messages.append(StatusText(
            Severity.WARNING, f"Mission {how} at item {self._executor.current_seq}"
        ))
        self._executor = None

    def _mission_step(self, estimate: Estimate, dt_s: float) -> None:
        """One AUTO tick: the mission's targets become the controllers' targets."""
        executor = self._executor
        assert executor is not None, "AUTO always has an executor"
        targets = executor.step(estimate.t_s, _measured_state(estimate))
        self._reached.extend(executor.drain_reached())
        self._mission_current = executor.current_seq
        if executor.finished:
            self._finish_mission(targets)
            return
        max_depth_m = self._params.value("MAX_DEPTH")
        self._reference_m = min(max_depth_m,
                                shape_depth_reference(self._reference_m, targets, dt_s))
        angle_max_rad = math.radians(self._params.value("ANGLE_MAX"))
        self._targets = Targets(
            self._reference_m,
            max(-angle_max_rad, min(angle_max_rad, targets.roll_rad)),
            max(-angle_max_rad, min(angle_max_rad, targets.pitch_rad)),
        )

    def _finish_mission(self, final: MissionTargets) -> None:
        """The last item completed: "Mission complete", then MIS_END_ACTION."""
        executor = self._executor
        assert executor is not None and executor.end_action is not None
        self._executor = None
        self._mission_current = len(self._mission)
        self._messages.append(StatusText(Severity.INFO, "Mission complete"))
        hold = executor.end_action is EndAction.HOLD_DEPTH
        if hold and self._check_mode(Mode.ALT_HOLD).accepted:
            self._enter_mode(Mode.ALT_HOLD)
            depth_m = self._reference_m if final.depth_m is None else final.depth_m
            self._targets = Targets(depth_m, 0.0, 0.0)
        else:
            self._enter_mode(Mode.SURFACE)

    # ----------------------------------------------------------------- status and record

    def _rebuild_status(self) -> VehicleStatus:
        return self._build_status(self._frame, self._estimator.estimate)

    def _build_status(
        self, frame: SensorFrame | None, estimate: Estimate | None
    ) -> VehicleStatus:
        self._frame = frame
        value = self._params.value
        targets = self._targets
        depth_target = targets.depth_m if self._mode in DEPTH_TARGET_MODES else None
        attitude_targets = self._mode in CLOSED_LOOP_MODES
        battery_v = math.nan if frame is None else frame.battery_v
        active = self._failsafes.active()
        if frame is None:
            system_state = SystemState.BOOT
        elif self._acting_failsafes():
            system_state = SystemState.CRITICAL
        else:
            system_state = SystemState.ACTIVE if self._armed else SystemState.STANDBY
        command = _NAN4 if self._command is None else self._command.target_mm
        return VehicleStatus(
            time_s=0.0 if estimate is None else estimate.t_s,
            mode=self._mode,
            armed=self._armed,
            system_state=system_state,
            roll_rad=math.nan if estimate is None else estimate.roll_rad,
            pitch_rad=math.nan if estimate is None else estimate.pitch_rad,
            yaw_rad=math.nan if estimate is None else estimate.yaw_rad,
            rate_body_rad_s=(
                (math.nan, math.nan, math.nan) if estimate is None else estimate.rate_body_rad_s
            ),
            depth_m=math.nan if estimate is None else estimate.depth_m,
            depth_rate_m_s=math.nan if estimate is None else estimate.depth_rate_m_s,
            target_depth_m=depth_target,
            target_roll_rad=targets.roll_rad if attitude_targets else None,
            target_pitch_rad=targets.pitch_rad if attitude_targets else None,
            piston_measured_mm=_NAN4 if frame is None else frame.piston_mm,
            piston_estimated_mm=_NAN4 if estimate is None else estimate.piston_mm,
            piston_command_mm=command,
            pressure_pa=math.nan if frame is None else frame.pressure_pa,
            surface_pressure_pa=self._estimator.surface_pressure_pa,
            temperature_c=math.nan if frame is None else frame.temperature_c,
            battery_v=battery_v,
            battery_remaining_pct=_battery_pct(
                battery_v, value("BATT_CRT_VOLT"), value("BATT_FULL_VOLT")
            ),
            leak=False if frame is None else frame.leak,
            mcu_link_up=self._mcu_link_up(),
            imu_healthy=self._imu_healthy(),
            baro_healthy=self._depth_healthy(),
            imu_calib=None if frame is None else frame.imu_calib,
            failsafes=tuple(f.name for f in active),
            mission_current=self._mission_current,
            mission_paused=self._paused(),
        )

    def _record(
        self,
        frame: SensorFrame,
        estimate: Estimate,
        output: ControlOutput | None,
        wanted_mm: FloatArray,
        command: PistonCommand,
    ) -> TickRecord:
        if output is None:
            terms = (_IDLE_TERMS, _IDLE_TERMS, _IDLE_TERMS)
            want: list[float] = [math.nan] * 3
            got: list[float] = [math.nan] * 3
            blocked = (0, 0, 0)
        else:
            terms = output.terms
            want = [float(w) for w in output.wrench_wanted]
            got = [float(w) for w in output.wrench_achieved]
            blocked = output.blocked
        status = self._status
        q, rates, calib = frame.quat_wxyz, frame.rate_body_rad_s, frame.imu_calib
        meas, est, alloc, cmd = frame.piston_mm, estimate.piston_mm, wanted_mm, command.target_mm
        return TickRecord(
            t_s=estimate.t_s, tick=frame.tick, pressure_pa=frame.pressure_pa,
            temperature_c=frame.temperature_c,
            quat_w=q[0], quat_x=q[1], quat_y=q[2], quat_z=q[3],
            rate_p_rad_s=rates[0], rate_q_rad_s=rates[1], rate_r_rad_s=rates[2],
            calib_sys=calib.system, calib_gyro=calib.gyro, calib_accel=calib.accel,
            calib_mag=calib.mag,
            meas_fl_mm=meas[0], meas_bl_mm=meas[1], meas_br_mm=meas[2], meas_fr_mm=meas[3],
            battery_v=frame.battery_v, leak=int(frame.leak), mcu_status=int(frame.status),
            depth_m=estimate.depth_m, depth_rate_m_s=estimate.depth_rate_m_s,
            roll_rad=estimate.roll_rad, pitch_rad=estimate.pitch_rad, yaw_rad=estimate.yaw_rad,
            est_fl_mm=est[0], est_bl_mm=est[1], est_br_mm=est[2], est_fr_mm=est[3],
            surface_pressure_pa=estimate.surface_pressure_pa,
            depth_valid=int(estimate.depth_valid), imu_valid=int(estimate.imu_valid),
            target_depth_m=_or_nan(status.target_depth_m),
            target_roll_rad=_or_nan(status.target_roll_rad),
            target_pitch_rad=_or_nan(status.target_pitch_rad),
            depth_p_mm=terms[0].p_mm, depth_i_mm=terms[0].i_mm, depth_d_mm=terms[0].d_mm,
            depth_out_mm=terms[0].output_mm,
            roll_p_mm=terms[1].p_mm, roll_i_mm=terms[1].i_mm, roll_d_mm=terms[1].d_mm,
            roll_out_mm=terms[1].output_mm,
            pitch_p_mm=terms[2].p_mm, pitch_i_mm=terms[2].i_mm, pitch_d_mm=terms[2].d_mm,
            pitch_out_mm=terms[2].output_mm,
            want_z_n=want[0], want_k_nm=want[1], want_m_nm=want[2],
            got_z_n=got[0], got_k_nm=got[1], got_m_nm=got[2],
            blocked_depth=blocked[0], blocked_roll=blocked[1], blocked_pitch=blocked[2],
            alloc_fl_mm=float(alloc[0]), alloc_bl_mm=float(alloc[1]),
            alloc_br_mm=float(alloc[2]), alloc_fr_mm=float(alloc[3]),
            cmd_fl_mm=cmd[0], cmd_bl_mm=cmd[1], cmd_br_mm=cmd[2], cmd_fr_mm=cmd[3],
            cmd_flags=int(command.flags), mode=int(self._mode), armed=int(self._armed),
            failsafe_bits=self._failsafes.bits(), ctrl_type=int(self._params.value("CTRL_TYPE")),
            hovering=int(self._hover is not None), mission_seq=status.mission_current,
        )

@dataclass(frozen=True, slots=True)
class _Now:
    """Vehicle time (s) and the state the mission executor is given."""

    t_s: float
    state: Measured


def _measured_state(estimate: Estimate) -> Measured:
    return Measured(estimate.depth_m, estimate.roll_rad, estimate.pitch_rad, estimate.yaw_rad)


def _quad(values: FloatArray) -> Quad:
    return (float(values[0]), float(values[1]), float(values[2]), float(values[3]))


def _measured_rates(estimate: Estimate) -> Targets:
    """Depth rate and the Euler-angle rates of roll and pitch from the body rates (ZYX)."""
    p, q, r = estimate.rate_body_rad_s
    roll, pitch = estimate.roll_rad, estimate.pitch_rad
    roll_rate = p + math.tan(pitch) * (math.sin(roll) * q + math.cos(roll) * r)
    pitch_rate = math.cos(roll) * q - math.sin(roll) * r
    return Targets(estimate.depth_rate_m_s, roll_rate, pitch_rate)


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else value


def _battery_pct(battery_v: float, empty_v: float, full_v: float) -> int:
    """Remaining charge, linear from empty_v (0 %) to full_v (100 %); -1 when not measured."""
    if not math.isfinite(battery_v) or full_v <= empty_v:
        return -1
    return round(100.0 * max(0.0, min(1.0, (battery_v - empty_v) / (full_v - empty_v))))
