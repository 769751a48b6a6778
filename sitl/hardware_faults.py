"""Hardware fault injection on the simulated vehicle: what fails on a real one besides the wire.

Sans-IO, on plant time (s since the run started, which keeps counting across an MCU reboot).
A run holds a list of `HardwareFault` windows, each active from `start_s` to `end_s` (for ever
when `end_s` is None). `Simulation` asks a `HardwareFaultPlan` at every tick what to do:

- MCU_REBOOT (an instant, at `start_s`): the microcontroller restarts. Its tick counter and
  its clock start again at 0 and its end of the link is new, so its watchdog is back in its
  boot state (no command yet: every piston driven out) until the daemon answers a frame.
- STUCK_PRESSURE: the Bar30 keeps returning the conversion it made when the fault began
  (pressure and temperature frozen bit for bit), while the MCU goes on framing it every tick.
  A steady sea is not this: a live sensor's noise (0.4 mbar RMS, two resolution steps) moves
  its reading from one sample to the next.
- STUCK_IMU: the BNO055 keeps returning its last attitude and rates, bit for bit.
- PISTON_STUCK (with a piston index): the piston jams where it is when the fault begins (the
  motor no longer moves it, whatever the command); its potentiometer reads the jammed position,
  so its feedback does not follow its command.
- LEAK: the leak sensor is wet.
- BROWNOUT (with a voltage): the battery sags to at most `volts` (V) under load.

Every fault but MCU_REBOOT ends at `end_s`: the sensor answers again, the piston frees, the
probe dries, the voltage comes back. Nothing here is random, so a fault plan never changes the
plant's noise stream.

On the command line (`reefglider-sitl --fault SPEC`, repeatable), SPEC is
`KIND[:ARG]@START[-END]` with times in s of vehicle time, e.g. `mcu-reboot@60`,
`stuck-pressure@30-90`, `stuck-imu@30`, `piston-stuck:FL@20-80`, `leak@10-20`,
`brownout:10.4@100-160`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from autopilot.link_contract import PISTON_NAMES, SensorFrame


class FaultKind(enum.Enum):
    """What fails; the value is the name used on the command line."""

    MCU_REBOOT = "mcu-reboot"
    STUCK_PRESSURE = "stuck-pressure"
    STUCK_IMU = "stuck-imu"
    PISTON_STUCK = "piston-stuck"
    LEAK = "leak"
    BROWNOUT = "brownout"


@dataclass(frozen=True, slots=True)
class HardwareFault:
    """One fault and when it acts.

    Attributes:
        kind: what fails.
        start_s: when it begins, s of plant time.
        end_s: when its cause goes, s (None: never; ignored for MCU_REBOOT, an instant).
        piston: the piston index (0..3, FL BL BR FR) for PISTON_STUCK, else None.
        volts: the sagged battery voltage (V) for BROWNOUT, else None.
    """

    kind: FaultKind
    start_s: float
    end_s: float | None = None
    piston: int | None = None
    volts: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"{self.kind.value}: start must be >= 0 s, got {self.start_s}")
        if self.end_s is not None and not (math.isfinite(self.end_s)
                                           and self.end_s > self.start_s):
            raise ValueError(f"{self.kind.value}: end {self.end_s} s must come after the "
                             f"start {self.start_s} s")
        if (self.kind is FaultKind.PISTON_STUCK) != (self.piston is not None):
            raise ValueError("a piston index goes with piston-stuck, and only with it")
        if self.piston is not None and not 0 <= self.piston < len(PISTON_NAMES):
            raise ValueError(f"piston index must be 0..3, got {self.piston}")
        if (self.kind is FaultKind.BROWNOUT) != (self.volts is not None):
            raise ValueError("a voltage goes with brownout, and only with it")
        if self.volts is not None and not (math.isfinite(self.volts) and self.volts >= 0.0):
            raise ValueError(f"brownout voltage must be >= 0 V, got {self.volts}")

    def active(self, t_s: float) -> bool:
        """The fault's cause is present at `t_s` (s); an MCU reboot is never "active"."""
        if self.kind is FaultKind.MCU_REBOOT:
            return False
        return self.start_s <= t_s + 1e-9 and (self.end_s is None or t_s + 1e-9 < self.end_s)


def parse_fault(spec: str) -> HardwareFault:
    """A fault from its command-line form `KIND[:ARG]@START[-END]` (see the module docstring).

    Raises:
        ValueError: the text is not a fault, with what is wrong.
    """
    head, at, when = spec.partition("@")
    if not at:
        raise ValueError(f"fault {spec!r}: expected KIND[:ARG]@START[-END]")
    name, _, arg = head.partition(":")
    try:
        kind = FaultKind(name.strip().lower())
    except ValueError:
        known = ", ".join(k.value for k in FaultKind)
        raise ValueError(f"fault {spec!r}: unknown kind {name!r} (known: {known})") from None
    start_text, dash, end_text = when.partition("-")
    try:
        start_s = float(start_text)
        end_s = float(end_text) if dash else None
    except ValueError:
        raise ValueError(f"fault {spec!r}: times must be numbers of seconds") from None
    piston = volts = None
    if kind is FaultKind.PISTON_STUCK:
        upper = arg.strip().upper()
        if upper not in PISTON_NAMES:
            raise ValueError(f"fault {spec!r}: name the piston, one of {', '.join(PISTON_NAMES)}")
        piston = PISTON_NAMES.index(upper)
    elif kind is FaultKind.BROWNOUT:
        try:
            volts = float(arg)
        except ValueError:
            raise ValueError(f"fault {spec!r}: give the sagged voltage, e.g. brownout:10.4@60"
                             ) from None
    elif arg:
        raise ValueError(f"fault {spec!r}: {kind.value} takes no argument")
    if kind is FaultKind.MCU_REBOOT and end_s is not None:
        raise ValueError(f"fault {spec!r}: an MCU reboot is an instant, give no end")
    return HardwareFault(kind, start_s, end_s, piston, volts)


class HardwareFaultPlan:
    """The faults of one run, applied tick by tick.

    Args:
        faults: the fault windows, in any order.
    """

    def __init__(self, faults: Sequence[HardwareFault] = ()) -> None:
        self._faults = tuple(faults)
        self._reboots = sorted(f.start_s for f in self._faults
                               if f.kind is FaultKind.MCU_REBOOT)
        self._frozen: dict[FaultKind, SensorFrame] = {}
        self._jammed_mm: dict[int, float] = {}

    @property
    def faults(self) -> tuple[HardwareFault, ...]:
        """The fault windows."""
        return self._faults

    @property
    def any(self) -> bool:
        """True when the plan holds a fault."""
        return bool(self._faults)

    def reboot_due(self, t_s: float) -> bool:
        """True once per MCU_REBOOT, at the first tick at or after its time (s)."""
        if self._reboots and self._reboots[0] <= t_s + 1e-9:
            self._reboots.pop(0)
            return True
        return False

    def _active(self, kind: FaultKind, t_s: float) -> list[HardwareFault]:
        return [f for f in self._faults if f.kind is kind and f.active(t_s)]

    def sensor_frame(self, frame: SensorFrame, t_s: float) -> SensorFrame:
        """What the MCU reports at `t_s` (s) instead of the healthy frame.

        Args:
            frame: the healthy sensors' frame of this tick.
            t_s: plant time of the tick, s.
        """
        frame = self._freeze(FaultKind.STUCK_PRESSURE, frame, t_s,
                             ("pressure_pa", "temperature_c"))
        frame = self._freeze(FaultKind.STUCK_IMU, frame, t_s, ("quat_wxyz", "rate_body_rad_s"))
        if self._active(FaultKind.LEAK, t_s):
            frame = replace(frame, leak=True)
        sags = [f.volts for f in self._active(FaultKind.BROWNOUT, t_s) if f.volts is not None]
        if sags:
            frame = replace(frame, battery_v=min(frame.battery_v, *sags))
        return frame

    def _freeze(self, kind: FaultKind, frame: SensorFrame, t_s: float,
                names: tuple[str, ...]) -> SensorFrame:
        if not self._active(kind, t_s):
            self._frozen.pop(kind, None)
            return frame
        held = self._frozen.setdefault(kind, frame)
        return replace(frame, **{name: getattr(held, name) for name in names})

    def piston_targets(self, targets_mm: Sequence[float], positions_mm: Sequence[float],
                       t_s: float) -> tuple[float, float, float, float]:
        """The targets the pistons actually follow at `t_s` (s): a jammed piston stays where
        it jammed.

        Args:
            targets_mm: the MCU's targets, FL BL BR FR (mm).
            positions_mm: the pistons' gear-side positions now (mm), where a new jam holds them.
            t_s: plant time, s.
        """
        out = [float(t) for t in targets_mm]
        jammed = {f.piston for f in self._active(FaultKind.PISTON_STUCK, t_s)}
        for index in range(len(out)):
            if index in jammed:
                out[index] = self._jammed_mm.setdefault(index, float(positions_mm[index]))
            else:
                self._jammed_mm.pop(index, None)
        return (out[0], out[1], out[2], out[3])
