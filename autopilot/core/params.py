"""The parameter registry: every tunable number of the core, validated (h2 `Settings` style).

A `ParamSpec` describes one parameter (ArduPilot-style name of at most 16 upper-case characters,
type, default, range, units, description); a `ParamStore` holds the current values in a stable
order, refuses anything out of range or NaN with a `ParamError` whose message is the reason, and
counts a version that moves on every stored change. Persistence is the runtime's job: the store
does no I/O, it only validates what `load()` is handed.

Failsafe actions share one encoding in every `FS_*_ENABLE` and `BATT_FS_*_ACT` parameter:
0 disabled, 1 warn, 2 hold depth (ALT_HOLD), 3 surface. ArduSub's "disarm" action is left out on
purpose: disarming stops the failsafes from acting, and surfacing is what a buoyancy vehicle
should do instead (docs/safety.md).

Water density is `WATER_DENSITY` in kg/m^3 (997 fresh, 1025 salt) rather than ArduSub's
dimensionless `BARO_SPEC_GRAV`, because the vehicle model's hydrostatics take rho directly.
"""

from __future__ import annotations

import enum
import math
import re
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from autopilot.errors import ParamError

NAME_PATTERN = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


class ParamType(enum.Enum):
    """Storage type of a parameter (MAVLink's MAV_PARAM_TYPE INT32 and REAL32)."""

    INT32 = enum.auto()
    REAL32 = enum.auto()


class FailsafeAction(enum.IntEnum):
    """The value of every `FS_*_ENABLE` / `BATT_FS_*_ACT` parameter, in escalating order."""

    DISABLED = 0
    WARN = 1
    HOLD_DEPTH = 2
    SURFACE = 3


class ControllerType(enum.IntEnum):
    """The value of `CTRL_TYPE`."""

    PAPER_MIXER = 0  # u_OL + the paper's mixer, projected onto the bounded allocation
    WRENCH = 1  # PIDs ask for heave force and roll/pitch moments; allocate_bounded solves
    CASCADE = 2  # depth by autopilot.core.heave (plan, observer, buoyancy), roll/pitch as WRENCH


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One parameter's definition.

    Attributes:
        name: ArduPilot-style name, upper case, at most 16 characters.
        type: INT32 or REAL32.
        default: value used until one is set or loaded.
        minimum: smallest accepted value (inclusive).
        maximum: largest accepted value (inclusive).
        units: unit a person types (e.g. "m", "deg", "s", "mm/m"); "" when dimensionless.
        description: one line for ground-station parameter lists.
    """

    name: str
    type: ParamType
    default: float
    minimum: float
    maximum: float
    units: str
    description: str

    def __post_init__(self) -> None:
        if not NAME_PATTERN.match(self.name):
            raise ValueError(
                f"parameter name {self.name!r} must be 1-16 characters of A-Z, 0-9 and _, "
                "starting with a letter"
            )
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)):
            raise ValueError(f"{self.name}: range must be finite")
        if self.minimum > self.maximum:
            raise ValueError(f"{self.name}: minimum {self.minimum} > maximum {self.maximum}")
        if self.type is ParamType.INT32 and not (
            float(self.minimum).is_integer() and float(self.maximum).is_integer()
        ):
            raise ValueError(f"{self.name}: integer parameter with a fractional range")
        reason = self.refusal(self.default)
        if reason is not None:
            raise ValueError(f"default refused: {reason}")

    def refusal(self, value: float) -> str | None:
        """Why `value` cannot be stored, or None when it can.

        Args:
            value: the candidate value.

        Returns:
            A reason a person can read, or None.
        """
        if not math.isfinite(value):
            return f"{self.name}: {value} is not a finite number"
        if (value < self.minimum or value > self.maximum) and \
                _float32(value) not in (_float32(self.minimum), _float32(self.maximum)):
            return f"{self.name}: {value:g} outside {self.minimum:g}..{self.maximum:g} {self.units}"
        if self.type is ParamType.INT32 and not float(value).is_integer():
            return f"{self.name}: {value:g} is not an integer"
        return None


def _float32(value: float) -> float:
    """`value` as the float32 of PARAM_SET / PARAM_VALUE carries it (inf beyond its range)."""
    try:
        return float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)


class ParamStore:
    """Current parameter values; implements `autopilot.core.api.ParamAccess`."""

    def __init__(self, specs: Sequence[ParamSpec]) -> None:
        """Build a store holding every default.

        Args:
            specs: the parameters, in the order that fixes their indices.

        Raises:
            ValueError: two specs share a name.
        """
        self._specs: tuple[ParamSpec, ...] = tuple(specs)
        self._index: dict[str, int] = {}
        for i, spec in enumerate(self._specs):
            if spec.name in self._index:
                raise ValueError(f"duplicate parameter {spec.name}")
            self._index[spec.name] = i
        self._values: list[float] = [float(spec.default) for spec in self._specs]
        self._version = 0

    def count(self) -> int:
        """Number of parameters."""
        return len(self._specs)

    def name_at(self, index: int) -> str:
        """Name of the parameter at `index` (0-based). Raises IndexError."""
        if not 0 <= index < len(self._specs):
            raise IndexError(f"parameter index {index} outside 0..{len(self._specs) - 1}")
        return self._specs[index].name

    def index_of(self, name: str) -> int | None:
        """Index of `name`, or None when there is no such parameter."""
        return self._index.get(name)

    def spec(self, name: str) -> ParamSpec:
        """The spec of `name`. Raises ParamError for an unknown name."""
        index = self._index.get(name)
        if index is None:
            raise ParamError(f"no parameter named {name!r}")
        return self._specs[index]

    def is_integer(self, name: str) -> bool:
        """True for INT32 parameters. Raises ParamError for an unknown name."""
        return self.spec(name).type is ParamType.INT32

    def value(self, name: str) -> float:
        """Current value. Raises ParamError for an unknown name."""
        self.spec(name)
        return self._values[self._index[name]]

    def set(self, name: str, value: float) -> float:
        """Validate and store `value`.

        Args:
            name: parameter name.
            value: new value (an INT32 parameter takes a whole number).

        Returns:
            The stored value.

        Raises:
            ParamError: unknown name, NaN or infinite, out of range, or fractional for INT32;
                nothing is changed.
        """
        spec = self.spec(name)
        value = float(value)
        reason = spec.refusal(value)
        if reason is not None:
            raise ParamError(reason)
        # A limit as PARAM_SET's float32 carries it (0.2 -> 0.2000000030) is the limit.
        value = min(max(value, spec.minimum), spec.maximum)
        index = self._index[name]
        if self._values[index] != value:
            self._values[index] = value
            self._version += 1
        return value

    def version(self) -> int:
        """Increases on every stored change."""
        return self._version

    def values(self) -> dict[str, float]:
        """All current values by name, in index order."""
        return {spec.name: self._values[i] for i, spec in enumerate(self._specs)}

    def load(self, stored: Mapping[str, float]) -> list[str]:
        """Apply persisted values; every entry that cannot be used is skipped, never raised.

        Args:
            stored: name -> value as read from the parameter file.

        Returns:
            One refusal reason per unknown or invalid entry (empty when all were applied).
        """
        refusals: list[str] = []
        for name, value in stored.items():
            try:
                self.set(name, float(value))
            except (ParamError, TypeError, ValueError) as err:
                refusals.append(str(err))
        return refusals


def _real(
    name: str, default: float, minimum: float, maximum: float, units: str, description: str
) -> ParamSpec:
    return ParamSpec(name, ParamType.REAL32, default, minimum, maximum, units, description)


def _int(
    name: str, default: int, minimum: int, maximum: int, units: str, description: str
) -> ParamSpec:
    return ParamSpec(name, ParamType.INT32, default, minimum, maximum, units, description)


def _action(name: str, default: FailsafeAction, what: str) -> ParamSpec:
    return _int(name, int(default), 0, 3, "", f"{what}: 0 off, 1 warn, 2 hold depth, 3 surface")


def _pid(
    axis: str, p: float, i: float, d: float, imax: float, fltd: float, units: str
) -> list[ParamSpec]:
    return [
        _real(f"{axis}_P", p, 0.0, 1000.0, f"mm/{units}", f"{axis} PID proportional gain"),
        _real(f"{axis}_I", i, 0.0, 1000.0, f"mm/({units} s)", f"{axis} PID integral gain"),
        _real(f"{axis}_D", d, 0.0, 10000.0, f"mm s/{units}", f"{axis} PID derivative gain"),
        _real(f"{axis}_IMAX", imax, 0.0, 100.0, "mm", f"{axis} PID integrator limit"),
        _real(f"{axis}_FLTD", fltd, 0.01, 25.0, "Hz", f"{axis} PID derivative filter cut-off"),
    ]


def default_param_specs() -> tuple[ParamSpec, ...]:
    """The core's parameters with their defaults, in index order.

    PID gains are in piston millimetres per unit of error (m for DEPTH, rad for ROLL and
    PITCH) for both controllers, so that `CTRL_TYPE` can be switched without retuning: the wrench
    controller scales each PID's output by the wrench one millimetre of its mixer column makes.
    """
    specs: list[ParamSpec] = [
        _int("CTRL_TYPE", int(ControllerType.CASCADE), 0, 2, "",
             "controller: 0 paper's mixer, 1 wrench allocation, 2 buoyancy-rate cascade"),
        *_pid("DEPTH", 40.0, 5.0, 150.0, 50.0, 2.0, "m"),
        *_pid("ROLL", 60.0, 30.0, 10.0, 30.0, 0.5, "rad"),
        *_pid("PITCH", 60.0, 30.0, 10.0, 30.0, 0.5, "rad"),
        _real("ALLOC_W_HEAVE", 1.0, 0.001, 10000.0, "1/N^2", "allocation weight on heave"),
        _real("ALLOC_W_ROLL", 100.0, 0.001, 10000.0, "1/(N m)^2", "allocation weight on roll"),
        _real("ALLOC_W_PITCH", 100.0, 0.001, 10000.0, "1/(N m)^2", "allocation weight on pitch"),
        _real("PSTN_DEADBAND", 0.0, 0.0, 10.0, "mm",
              "a piston target moves only when the new one differs by more"),
        _real("HOVER_BAND", 0.03, 0.0, 0.5, "m",
              "hold the pistons still within this of the depth target (0: never)"),
        _real("HOVER_ATT_BAND", 2.0, 0.1, 10.0, "deg",
              "attitude band for holding the pistons still"),
        _real("HOVER_TIME", 8.0, 1.0, 600.0, "s",
              "settled within half the bands this long before holding still"),
        _real("HOLD_DBAND", 0.01, 0.0, 0.2, "m",
              "quiet hold: a buoyancy step when the (predicted) depth error leaves this (0 off)"),
        _real("HOLD_HYST", 0.5, 0.05, 1.0, "",
              "quiet hold: steps go on until back within this share of HOLD_DBAND"),
        _real("HOLD_INTERVAL", 10.0, 1.0, 600.0, "s",
              "quiet hold: least time between two buoyancy steps, and the look-ahead"),
        _real("HOLD_STEP_MAX", 3.0, 0.5, 20.0, "mm", "quiet hold: the largest buoyancy step"),
        _real("DEPTH_DEADBAND", 0.0, 0.0, 0.2, "m",
              "depth errors within this count as none for the depth P and I terms"),
        _real("DEPTH_SPEED_MAX", 0.05, 0.005, 0.5, "m/s",
              "largest planned vertical speed towards a new depth target"),
        _real("DEPTH_ACCEL_MAX", 0.005, 0.0005, 0.1, "m/s^2",
              "largest planned vertical acceleration towards a new depth target"),
        _real("WATER_DENSITY", 997.0, 950.0, 1100.0, "kg/m^3",
              "water density for depth and the model (997 fresh, 1025 salt)"),
        _real("SURFACE_DEPTH", 0.10, 0.0, 2.0, "m", "shallower than this counts as surfaced"),
        _real("EST_VZ_TC", 0.7, 0.02, 10.0, "s", "depth and vertical speed filter time constant"),
        _real("ANGLE_MAX", 30.0, 1.0, 45.0, "deg",
              "largest roll or pitch target (pilot sticks, GUIDED)"),
        _real("ANGLE_RATE_MAX", 2.0, 0.1, 30.0, "deg/s",
              "largest rate at which roll and pitch set points move to a new target"),
        _int("ARMING_CHECK", 1, 0, 1, "", "pre-arm checks: 1 all, 0 none"),
        _int("ARMING_IMU_CAL", 1, 0, 3, "", "least BNO055 gyro and accel calibration to arm"),
        _action("FS_MCU_ENABLE", FailsafeAction.SURFACE, "MCU link lost"),
        _action("FS_DEPTH_ENABLE", FailsafeAction.SURFACE, "depth sensor stale or implausible"),
        _real("FS_DEPTH_TIMEOUT", 1.0, 0.1, 30.0, "s", "no valid depth sample for this long"),
        _real("FS_DEPTH_RATE", 2.0, 0.1, 20.0, "m/s",
              "a depth jump faster than this is implausible"),
        _action("FS_IMU_ENABLE", FailsafeAction.SURFACE, "IMU stale"),
        _real("FS_IMU_TIMEOUT", 1.0, 0.1, 30.0, "s", "no valid IMU sample for this long"),
        _action("FS_LEAK_ENABLE", FailsafeAction.SURFACE, "leak detected"),
        _real("BATT_LOW_VOLT", 10.5, 0.0, 60.0, "V", "low battery threshold (0 disables)"),
        _real("BATT_CRT_VOLT", 9.9, 0.0, 60.0, "V", "critical battery threshold (0 disables)"),
        _real("BATT_FULL_VOLT", 12.6, 1.0, 60.0, "V", "voltage reported as 100 %"),
        _real("BATT_LOW_TIMER", 10.0, 0.0, 120.0, "s", "below a threshold this long to act"),
        _action("BATT_FS_LOW_ACT", FailsafeAction.WARN, "low battery"),
        _action("BATT_FS_CRT_ACT", FailsafeAction.SURFACE, "critical battery"),
        _real("MAX_DEPTH", 10.0, 0.5, 12.0, "m", "deepest allowed depth (hull rated ~12 m)"),
        _action("FS_MAXD_ENABLE", FailsafeAction.SURFACE, "maximum depth exceeded"),
        _real("FS_MAXD_TIME", 2.0, 0.0, 60.0, "s",
              "deeper than FS_MAXD_WARN or MAX_DEPTH this long to warn or act"),
        _real("FS_MAXD_WARN", 8.0, 0.0, 12.0, "m",
              "warning depth, said before MAX_DEPTH acts (0: no warning)"),
        _real("FS_STUCK_TIME", 2.0, 0.0, 60.0, "s",
              "a sensor repeating every channel bit for bit this long is stuck (0: off)"),
        _action("FS_PSTN_ENABLE", FailsafeAction.SURFACE, "a piston not following its command"),
        _real("FS_PSTN_TIME", 5.0, 0.0, 60.0, "s",
              "a driven piston not 1 mm closer to its target in this long is stuck (0: off)"),
        _real("FS_REPEAT_S", 20.0, 0.0, 600.0, "s",
              "an active failsafe's message is sent again this often (0: once)"),
        _int("DISARM_FLOAT", 1, 0, 1, "",
             "disarmed: 1 every piston out (floats), 0 held where it is (bench work)"),
        _action("FS_ATT_ENABLE", FailsafeAction.SURFACE, "attitude beyond FS_ATT_ANGLE"),
        _real("FS_ATT_ANGLE", 45.0, 5.0, 90.0, "deg", "roll or pitch beyond this is abnormal"),
        _real("FS_ATT_TIME", 5.0, 0.0, 120.0, "s", "beyond FS_ATT_ANGLE this long to act"),
        _action("FS_GCS_ENABLE", FailsafeAction.HOLD_DEPTH,
                "GCS heartbeat lost in MANUAL or STABILIZE"),
        _real("FS_GCS_TIMEOUT", 5.0, 0.5, 120.0, "s", "no GCS heartbeat for this long"),
        _int("MIS_END_ACTION", 1, 0, 1, "", "after the last mission item: 0 hold depth, 1 surface"),
        _real("MIS_DEPTH_ACC", 0.03, 0.005, 1.0, "m", "mission depth acceptance band"),
        _real("MIS_VSPD_MAX", 0.05, 0.0, 0.5, "m/s",
              "mission vertical speed limit for depth changes (0: none)"),
        _real("MIS_YAW_ACC", 5.0, 0.5, 45.0, "deg", "a mission turn is done within this"),
        _real("MIS_YAW_PITCH", 15.0, 1.0, 20.0, "deg", "pitch amplitude of a yaw manoeuvre"),
        _real("MIS_YAW_ROLL", 12.0, 1.0, 20.0, "deg", "roll amplitude of a yaw manoeuvre"),
        _real("MIS_YAW_SETTLE", 3.0, 0.0, 60.0, "s",
              "each yaw manoeuvre phase holds its attitude this long"),
        _real("MIS_YAW_GAIN", 1.0, 0.1, 30.0, "",
              "measured over predicted turn assumed before the first measurement"),
        _real("HV_MARGIN", 0.8, 0.1, 1.0, "",
              "CTRL_TYPE 2: share of the piston speed a depth change is planned with"),
        _real("HV_BW", 0.5, 0.05, 3.0, "rad/s", "CTRL_TYPE 2: depth feedback bandwidth"),
        _real("HV_OBS_BW", 1.0, 0.05, 5.0, "rad/s",
              "CTRL_TYPE 2: bandwidth of the depth, speed and buoyancy observer"),
        _real("HV_ATT_SHARE", 0.05, 0.0, 1.0, "",
              "CTRL_TYPE 2: least piston speed share for roll and pitch at the surface"),
        # The position estimate and the navigation planner (autopilot.core.positioning).
        _real("EST_GLIDE_X", 2.2, 0.0, 20.0, "", "glide coefficient tilting along x (pitch)"),
        _real("EST_GLIDE_Y", 1.6, 0.0, 20.0, "", "glide coefficient tilting along y (roll)"),
        _real("EST_GLIDE_EXP", 0.5, 0.1, 2.0, "", "glide ratio grows as tan(tilt) to this"),
        _real("EST_GLIDE_ERR", 0.3, 0.0, 2.0, "", "glide velocity 1-sigma error, fraction"),
        _real("EST_GLIDE_TC", 2.0, 0.1, 600.0, "s", "correlation time of the glide error"),
        _real("EST_CURR_SD", 0.02, 0.0, 1.0, "m/s", "prior 1-sigma of the water current"),
        _real("EST_GLIDE_BIAS", 0.2, 0.0, 2.0, "", "prior 1-sigma of the glide scale error"),
        _real("NAV_FIX_GATE", 5.0, 1.0, 100.0, "", "largest accepted fix distance, sigmas"),
        _int("NAV_DR_ENABLE", 0, 0, 1, "", "navigate on dead reckoning alone: 0 no, 1 yes"),
        _real("NAV_ORIGIN_LAT", 0.0, -90.0, 90.0, "deg", "global origin latitude (0,0: none)"),
        _real("NAV_ORIGIN_LON", 0.0, -180.0, 180.0, "deg", "global origin longitude"),
        _real("NAV_TILT_MAX", 10.0, 1.0, 25.0, "deg", "largest glide tilt"),
        _real("NAV_RATE_FAST", 0.05, 0.005, 0.5, "m/s", "yo vertical rate, least time"),
        _real("NAV_RATE_ECO", 0.03, 0.005, 0.5, "m/s", "yo vertical rate, least energy"),
        _int("NAV_OPTIMISE", 1, 0, 1, "",
             "legs for: 0 least time, 1 least piston energy"),
        _real("NAV_TOP_DEPTH", 0.5, 0.0, 12.0, "m", "top of the yo"),
        _real("NAV_SPAN_MIN", 0.3, 0.05, 12.0, "m", "shortest half-cycle of the yo"),
        _real("NAV_ACCEPT", 0.3, 0.02, 100.0, "m", "default acceptance radius"),
        _real("NAV_LOIT_SPAN", 0.6, 0.1, 12.0, "m", "depth span of a loiter's glide back"),
        # Trim learning (autopilot.core.trim_learning).
        _int("TRIM_LEARN", 1, 0, 1, "",
             "save the trim learned at rest on disarm, the next dive starts from it: 0 no, 1 yes"),
        _real("TRIM_TAU", 30.0, 1.0, 3600.0, "s", "averaging time of the trim estimate"),
        _real("TRIM_MIN_TIME", 20.0, 0.0, 3600.0, "s",
              "steady time a dive needs before its trim is saved"),
        _real("TRIM_DEPTH_MIN", 0.15, 0.0, 12.0, "m",
              "shallower than this the trim is not estimated (not fully submerged)"),
    ]
    return tuple(specs)
