"""State estimation from one sensor frame per tick: depth, vertical speed, attitude, pistons.

- Depth is `(p - p_surface) / (rho * g)` with rho from WATER_DENSITY. The surface pressure is
  the pressure at the first valid sample after boot, from a straight line fitted to the valid
  samples of the first SURFACE_FIT_S (or up to arming, if that comes first): their mean while
  the line is level within its noise (one Bar30 sample carries a few mm of noise and
  quantisation, the mean of 26 a fifth of that), else the line's value at its start, so that a
  vehicle already moving (a heavy one sinking, a daemon restarted under way) does not bias it.
  It can be re-captured while at the surface, and is fitted again from there while disarmed.
  A pressure sample is valid when the MCU reports no BARO_FAULT, it is finite, the depth it gives
  lies within the Bar30's span (-1 m .. 300 m), and it does not imply a vertical speed above
  FS_DEPTH_RATE since the last valid one (after twice FS_DEPTH_TIMEOUT without a valid sample,
  when the depth failsafe has had its say, the next in-span sample is taken as is). Invalid
  samples leave the depth where it was.
- Depth and vertical speed come out of a critically damped alpha-beta tracker on the valid
  depths, with natural frequency 1 / EST_VZ_TC: the Bar30's noise (a few mm) would otherwise
  make the depth PID's derivative, and so the pistons, dither.
- Attitude (roll, pitch, yaw) comes from the BNO055 quaternion and the body rates from its gyro,
  valid when there is no IMU_FAULT, everything is finite and the quaternion's norm is within 10 %.
- Each piston is the measured position where the potentiometer gives one, otherwise a model that
  moves towards the last command at the actuator's no-load speed (and stays put under HOLD).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from autopilot.link_contract import McuStatus, Quad, SensorFrame, Vec3
from autopilot.model.frames import quaternion_to_euler
from autopilot.model.hydrostatics import GRAVITY_M_S2

DEPTH_SPAN_M: tuple[float, float] = (-1.0, 300.0)
QUATERNION_NORM_TOLERANCE = 0.1
PISTON_MEASURED_SPAN_MM: tuple[float, float] = (-5.0, 105.0)
SURFACE_FIT_S = 0.5
"""How long after the first valid pressure sample the surface line is fitted, s."""
SURFACE_FIT_TOLERANCE_PA = 150.0
"""A sample further than this from the line so far (1.5 cm of water, nearly four times the
Bar30's noise) ends the fit: the vehicle was moved in a way a line does not follow. A fit ended
early by noise alone has only fewer samples."""


@dataclass(frozen=True, slots=True)
class EstimatorConfig:
    """What the estimator takes from the parameters and the vehicle model.

    Attributes:
        rho_kg_m3: water density, kg/m^3.
        vz_time_constant_s: depth tracker time constant (1 / natural frequency), s.
        depth_rate_limit_m_s: depth jumps faster than this are implausible, m/s.
        depth_timeout_s: after twice this long without a valid sample the next in-span one is
            trusted, s.
        piston_speed_mm_s: speed of the piston model, mm/s.
    """

    rho_kg_m3: float
    vz_time_constant_s: float
    depth_rate_limit_m_s: float
    depth_timeout_s: float
    piston_speed_mm_s: float


@dataclass(frozen=True, slots=True)
class Estimate:
    """The estimator's output after one frame.

    Attributes:
        t_s: vehicle time of the frame, s.
        depth_m: filtered depth positive down, m (held when this sample is not valid).
        depth_rate_m_s: vertical speed, positive descending, m/s.
        roll_rad, pitch_rad, yaw_rad: attitude, rad (the last valid one when this sample is not).
        rate_body_rad_s: body rates (p, q, r), rad/s.
        piston_mm: estimated piston positions (FL, BL, BR, FR), mm.
        pressure_pa: this frame's pressure, Pa.
        surface_pressure_pa: the surface reference, Pa; NaN before the first valid sample.
        depth_valid: this frame's pressure was used.
        imu_valid: this frame's attitude was used.
        depth_age_s: time since the last valid pressure sample, s (inf before the first).
        imu_age_s: time since the last valid IMU sample, s (inf before the first).
    """

    t_s: float
    depth_m: float
    depth_rate_m_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rate_body_rad_s: Vec3
    piston_mm: Quad
    pressure_pa: float
    surface_pressure_pa: float
    depth_valid: bool
    imu_valid: bool
    depth_age_s: float
    imu_age_s: float


@dataclass(frozen=True, slots=True)
class SurfaceFit:
    """A least-squares line through the valid pressure samples of the surface window; times and
    pressures relative to its first sample.

    Attributes:
        t0_s, p0_pa: the first sample's vehicle time (s) and pressure (Pa).
        samples: how many samples the fit holds.
        sum_t, sum_tt, sum_p, sum_tp, sum_pp: the sums of the regression, s, s^2, Pa, Pa s,
            Pa^2.
        closed: no further sample joins it.
    """

    t0_s: float
    p0_pa: float
    samples: int = 1
    sum_t: float = 0.0
    sum_tt: float = 0.0
    sum_p: float = 0.0
    sum_tp: float = 0.0
    sum_pp: float = 0.0
    closed: bool = False

    @property
    def pressure_pa(self) -> float:
        """The surface reference, Pa: the samples' mean while the line is level within three
        standard errors of its slope (a vehicle at rest: the mean has half the line's noise),
        else the line's value at the first sample (a vehicle moving)."""
        n = self.samples
        stt = self.sum_tt - self.sum_t * self.sum_t / n
        if n < 4 or stt <= 0.0:
            return self.p0_pa + self.sum_p / n
        intercept, slope = self._line()
        stp = self.sum_tp - self.sum_t * self.sum_p / n
        spp = self.sum_pp - self.sum_p * self.sum_p / n
        residual_var = max(spp - slope * stp, 0.0) / (n - 2)
        if slope * slope * stt <= 9.0 * residual_var:
            return self.p0_pa + self.sum_p / n
        return self.p0_pa + intercept

    def add(self, t_s: float, pressure_pa: float) -> SurfaceFit:
        """The fit after one more valid sample: with it, or closed (after the window, or off the
        line by more than SURFACE_FIT_TOLERANCE_PA; off the mean while the line has fewer than
        10 samples, too few to extrapolate)."""
        if self.closed:
            return self
        t, p = t_s - self.t0_s, pressure_pa - self.p0_pa
        intercept, slope = self._line()
        expected = intercept + slope * t if self.samples >= 10 else self.sum_p / self.samples
        if t > SURFACE_FIT_S or abs(p - expected) > SURFACE_FIT_TOLERANCE_PA:
            return dataclasses.replace(self, closed=True)
        return SurfaceFit(self.t0_s, self.p0_pa, self.samples + 1, self.sum_t + t,
                          self.sum_tt + t * t, self.sum_p + p, self.sum_tp + t * p,
                          self.sum_pp + p * p)

    def _line(self) -> tuple[float, float]:
        """Intercept (Pa, relative to p0) and slope (Pa/s); level through p0 below 3 samples."""
        n = self.samples
        det = n * self.sum_tt - self.sum_t * self.sum_t
        if n < 3 or det <= 0.0:
            return 0.0, 0.0
        intercept = (self.sum_p * self.sum_tt - self.sum_t * self.sum_tp) / det
        return intercept, (n * self.sum_tp - self.sum_t * self.sum_p) / det


@dataclass(frozen=True, slots=True)
class EstimatorState:
    """What the estimator remembers; `estimate` is None before the first frame, `surface` before
    the first valid pressure sample."""

    estimate: Estimate | None = None
    surface: SurfaceFit | None = None
    last_depth_t_s: float = -math.inf
    last_imu_t_s: float = -math.inf

    @property
    def surface_pressure_pa(self) -> float:
        """The surface reference, Pa; NaN before the first valid pressure sample."""
        return math.nan if self.surface is None else self.surface.pressure_pa


def depth_from_pressure_m(pressure_pa: float, surface_pressure_pa: float, rho: float) -> float:
    """Depth below the surface reference, m: (p - p_surface) / (rho g)."""
    return (pressure_pa - surface_pressure_pa) / (rho * GRAVITY_M_S2)


def estimate_step(
    config: EstimatorConfig,
    state: EstimatorState,
    frame: SensorFrame,
    command_mm: Quad | None,
    holding: bool,
) -> EstimatorState:
    """Fold one sensor frame into the estimate.

    Args:
        config: densities, filter constants and limits.
        state: the previous state.
        frame: this tick's sensor frame.
        command_mm: piston targets sent after the previous frame, None before the first.
        holding: the previous command told the pistons to hold.

    Returns:
        The new state; its `estimate` is this frame's estimate.
    """
    t_s = frame.mcu_time_us * 1e-6
    previous = state.estimate
    dt_s = 0.0 if previous is None else max(0.0, t_s - previous.t_s)
    surface = state.surface
    first_sample = surface is None and _pressure_usable(frame)
    if first_sample:
        surface = SurfaceFit(t_s, frame.pressure_pa)
    surface_pa = math.nan if surface is None else surface.pressure_pa

    depth_m = 0.0 if previous is None else previous.depth_m
    rate_m_s = 0.0 if previous is None else previous.depth_rate_m_s
    depth_valid = False
    last_depth_t = state.last_depth_t_s
    if _pressure_usable(frame) and not math.isnan(surface_pa):
        candidate = depth_from_pressure_m(frame.pressure_pa, surface_pa, config.rho_kg_m3)
        in_span = DEPTH_SPAN_M[0] <= candidate <= DEPTH_SPAN_M[1]
        gap_s = t_s - last_depth_t
        plausible = (
            gap_s > 2.0 * config.depth_timeout_s
            or abs(candidate - depth_m) <= config.depth_rate_limit_m_s * gap_s + 0.05
        )
        if in_span and plausible:
            if previous is None or gap_s > config.depth_timeout_s or gap_s <= 0.0:
                depth_m, rate_m_s = candidate, 0.0
            else:
                depth_m, rate_m_s = _track(depth_m, rate_m_s, candidate, gap_s,
                                           1.0 / config.vz_time_constant_s)
            depth_valid = True
            last_depth_t = t_s
            if surface is not None and not first_sample:
                surface = surface.add(t_s, frame.pressure_pa)

    imu_valid = _imu_usable(frame)
    last_imu_t = state.last_imu_t_s
    if imu_valid:
        roll, pitch, yaw = quaternion_to_euler(frame.quat_wxyz)
        rates = frame.rate_body_rad_s
        last_imu_t = t_s
    elif previous is not None:
        roll, pitch, yaw = previous.roll_rad, previous.pitch_rad, previous.yaw_rad
        rates = previous.rate_body_rad_s
    else:
        roll, pitch, yaw, rates = 0.0, 0.0, 0.0, (0.0, 0.0, 0.0)

    pistons = _pistons(config, previous, frame, command_mm, holding, dt_s)
    estimate = Estimate(
        t_s, depth_m, rate_m_s, roll, pitch, yaw, rates, pistons, frame.pressure_pa, surface_pa,
        depth_valid, imu_valid, t_s - last_depth_t, t_s - last_imu_t,
    )
    return EstimatorState(estimate, surface, last_depth_t, last_imu_t)


def end_surface_fit(state: EstimatorState) -> EstimatorState:
    """No further sample joins the surface fit (on arming: the vehicle may move from now on)."""
    if state.surface is None or state.surface.closed:
        return state
    return dataclasses.replace(state, surface=dataclasses.replace(state.surface, closed=True))


def recapture_surface(state: EstimatorState, rho_kg_m3: float) -> EstimatorState:
    """Take the latest valid pressure as the surface reference (depth becomes 0), refined by the
    next SURFACE_FIT_S of samples as at boot (the caller ends the fit when armed).

    Args:
        state: the current state; its latest frame must have had a valid depth.
        rho_kg_m3: water density, kg/m^3.

    Returns:
        The new state.

    Raises:
        ValueError: there is no valid pressure sample in the latest frame.
    """
    estimate = state.estimate
    if estimate is None or not estimate.depth_valid:
        raise ValueError("no valid pressure sample to take as the surface")
    new_estimate = Estimate(
        estimate.t_s, 0.0, estimate.depth_rate_m_s, estimate.roll_rad, estimate.pitch_rad,
        estimate.yaw_rad, estimate.rate_body_rad_s, estimate.piston_mm, estimate.pressure_pa,
        estimate.pressure_pa, True, estimate.imu_valid, estimate.depth_age_s, estimate.imu_age_s,
    )
    return EstimatorState(new_estimate, SurfaceFit(estimate.t_s, estimate.pressure_pa),
                          state.last_depth_t_s, state.last_imu_t_s)


def _track(
    depth_m: float, rate_m_s: float, measured_m: float, dt_s: float, omega_rad_s: float
) -> tuple[float, float]:
    """One step of a critically damped alpha-beta tracker (natural frequency omega): no lag on
    a constant descent, and the Bar30's few millimetres of noise barely reach the rate."""
    predicted_m = depth_m + rate_m_s * dt_s
    residual_m = measured_m - predicted_m
    alpha = min(1.0, 2.0 * omega_rad_s * dt_s)
    beta = min(alpha, (omega_rad_s * dt_s) ** 2)
    return predicted_m + alpha * residual_m, rate_m_s + beta / dt_s * residual_m


def _pressure_usable(frame: SensorFrame) -> bool:
    return not (frame.status & McuStatus.BARO_FAULT) and math.isfinite(frame.pressure_pa)


def _imu_usable(frame: SensorFrame) -> bool:
    if frame.status & McuStatus.IMU_FAULT:
        return False
    values = (*frame.quat_wxyz, *frame.rate_body_rad_s)
    if not all(math.isfinite(v) for v in values):
        return False
    norm = math.sqrt(sum(q * q for q in frame.quat_wxyz))
    return abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE


def _pistons(
    config: EstimatorConfig,
    previous: Estimate | None,
    frame: SensorFrame,
    command_mm: Quad | None,
    holding: bool,
    dt_s: float,
) -> Quad:
    result: list[float] = []
    for i, measured in enumerate(frame.piston_mm):
        if PISTON_MEASURED_SPAN_MM[0] <= measured <= PISTON_MEASURED_SPAN_MM[1]:
            result.append(measured)
            continue
        if previous is None or math.isnan(previous.piston_mm[i]):
            start = math.nan if command_mm is None else command_mm[i]
        else:
            start = previous.piston_mm[i]
        if command_mm is None or holding or math.isnan(start):
            result.append(start)
            continue
        step = config.piston_speed_mm_s * dt_s
        result.append(start + max(-step, min(step, command_mm[i] - start)))
    return (result[0], result[1], result[2], result[3])
