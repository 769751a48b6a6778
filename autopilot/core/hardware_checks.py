"""Hardware checks on the MCU's frames: an MCU that rebooted, a sensor that froze, a piston whose
feedback does not follow its command. Pure: frames and commands in, findings out; no clock.

Theory of operation.

- `McuClock` keeps vehicle time continuous. The MCU's tick counter and clock start again at 0
  when it reboots (a brown-out, its own watchdog, a firmware fault). Every timer of the core
  runs on vehicle time, so a clock that jumps back by an hour would freeze them all; instead a
  frame whose tick or MCU time goes backwards is a reboot: it is reported once (`McuReboot`),
  and from then on vehicle time is the MCU time plus an offset that puts the new boot's first
  frame one tick after the last frame of the old one. The frame's own tick is left as it is:
  the command must echo it.

- `StuckDetector` tells a frozen sensor from a steady sea. ArduSub flagged "depth sensor error"
  when the pressure had not changed for 2 s (ArduPilot issue #30854), which a still sub in
  still water does: the value alone cannot tell stuck from steady. What can is the sensor's
  noise, counted on the MCU's own tick counter: a live Bar30 reports pressure with 0.4 mbar RMS
  noise on a 0.2 mbar step and temperature with 0.01 C noise on a 0.01 C step, so two
  consecutive samples are bit-identical in both channels about 4 % of the time, and `n` in a row
  with probability about 0.04^n. A sensor is stuck only when every one of its channels (pressure
  and temperature; for the BNO055 the quaternion and the three rates) repeats bit for bit on
  every new MCU tick for `stuck_s` of vehicle time (2 s: 100 samples, a chance of 10^-140 for a
  live Bar30, where steady water trips a value-change timeout every time). Frames that carry
  no new tick (a repeat) do not count; an invalid sample (NaN, a fault bit) resets the count,
  since the staleness failsafes own that case. It clears on the first sample that differs.

- `PistonFollowDetector` finds a piston that does not follow its command. While the MCU drives
  the pistons (armed, no HOLD, its watchdog not surfacing), each piston whose measured position
  (potentiometer) is more than `band_mm` from its target must move at least `progress_mm`
  towards it within `window_s` (the window restarts when the target changes side); a P16 moves
  2.5-4.8 mm/s, so 1 mm in 5 s is far below what a free piston does even at the stall-limited
  load, and a target that keeps moving (a controller winding up against a jam) cannot hide a
  piston that does not move. A piston without a potentiometer (NaN) is never judged. It clears
  when the piston makes that progress again or reaches its target band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from autopilot.link_contract import (
    PISTON_NAMES,
    CommandFlags,
    McuStatus,
    PistonCommand,
    SensorFrame,
)

TICK_US = 20_000  # the MCU's 50 Hz tick


@dataclass(frozen=True, slots=True)
class McuReboot:
    """The MCU restarted between two frames.

    Attributes:
        last_tick: the last tick before the restart.
        last_mcu_time_s: its MCU time, s.
        tick: the first tick after it.
        vehicle_time_s: the vehicle time given to the first frame after it, s.
    """

    last_tick: int
    last_mcu_time_s: float
    tick: int
    vehicle_time_s: float

    def describe(self) -> str:
        """One line for the operator (one STATUSTEXT)."""
        return f"MCU rebooted (tick {self.last_tick} -> {self.tick}), resumed"


class McuClock:
    """Vehicle time continuous across MCU reboots (see the module docstring)."""

    def __init__(self) -> None:
        self._offset_us = 0
        self._last: SensorFrame | None = None
        self.reboots = 0

    def rebase(self, frame: SensorFrame) -> tuple[SensorFrame, McuReboot | None]:
        """The frame with its MCU time turned into vehicle time (µs), and the reboot it shows.

        Args:
            frame: the frame as the MCU sent it.

        Returns:
            (the frame with `mcu_time_us` on the vehicle's continuous clock, the reboot found
            between the previous frame and this one, or None).
        """
        last = self._last
        reboot = None
        if last is not None and (frame.tick < last.tick or frame.mcu_time_us < last.mcu_time_us):
            previous_us = last.mcu_time_us + self._offset_us
            self._offset_us = previous_us + TICK_US - frame.mcu_time_us
            self.reboots += 1
            reboot = McuReboot(last.tick, last.mcu_time_us * 1e-6, frame.tick,
                               (frame.mcu_time_us + self._offset_us) * 1e-6)
        self._last = frame
        if not self._offset_us:
            return frame, reboot
        return replace(frame, mcu_time_us=frame.mcu_time_us + self._offset_us), reboot


def pressure_channels(frame: SensorFrame) -> tuple[float, ...] | None:
    """The Bar30's channels, or None when the sample is not valid."""
    if frame.status & McuStatus.BARO_FAULT:
        return None
    channels = (frame.pressure_pa, frame.temperature_c)
    return channels if all(math.isfinite(c) for c in channels) else None


def imu_channels(frame: SensorFrame) -> tuple[float, ...] | None:
    """The BNO055's channels, or None when the sample is not valid."""
    if frame.status & McuStatus.IMU_FAULT:
        return None
    channels = (*frame.quat_wxyz, *frame.rate_body_rad_s)
    return channels if all(math.isfinite(c) for c in channels) else None


class StuckDetector:
    """One sensor's stuck check (see the module docstring).

    Args:
        name: the sensor, for messages ("depth sensor", "IMU").
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._last: tuple[float, ...] | None = None
        self._last_tick: int | None = None
        self._same_since_s: float | None = None
        self._stuck = False

    @property
    def stuck(self) -> bool:
        """The sensor is judged stuck."""
        return self._stuck

    def frozen_s(self, t_s: float) -> float:
        """How long every channel has repeated bit for bit, s (0 when it has not)."""
        return 0.0 if self._same_since_s is None else t_s - self._same_since_s

    def update(self, t_s: float, tick: int, channels: tuple[float, ...] | None,
               stuck_s: float) -> bool:
        """Judge one sample.

        Args:
            t_s: vehicle time of the frame, s.
            tick: the MCU's tick of the frame (samples are counted on it).
            channels: the sensor's channels this frame, None when invalid.
            stuck_s: repeated this long (s of vehicle time) is stuck; 0 turns the check off.

        Returns:
            Whether the sensor is stuck now.
        """
        if channels is None or stuck_s <= 0.0:
            self._last, self._same_since_s, self._stuck = channels, None, False
            self._last_tick = tick
            return False
        if tick == self._last_tick:
            return self._stuck  # the same MCU sample again: nothing new to judge
        self._last_tick = tick
        if channels != self._last:
            self._last, self._same_since_s, self._stuck = channels, None, False
            return False
        if self._same_since_s is None:
            self._same_since_s = t_s - (TICK_US * 1e-6)  # the first repeat covers one tick
        self._stuck = t_s - self._same_since_s >= stuck_s - 1e-9
        return self._stuck


@dataclass(frozen=True, slots=True)
class FollowConfig:
    """When a piston counts as not following.

    Attributes:
        band_mm: a piston this close to its target is where it should be, mm: a free P16
            rests within its RC board's deadband (0.3 mm), its backlash (0.3 mm) and a
            potentiometer step (0.1 mm) of its target. Wider, a piston jammed a millimetre or
            two from where a controller holding depth keeps its target (CTRL_TYPE 2 moves the
            targets by about a millimetre at a hold) drifts in and out of the band and is never
            judged.
        progress_mm: the least progress towards the target within `window_s`, mm.
        window_s: the time it has to make that progress, s (0 turns the check off).
    """

    band_mm: float = 1.0
    progress_mm: float = 1.0
    window_s: float = 5.0


class PistonFollowDetector:
    """Which pistons' feedback does not follow their command (see the module docstring)."""

    def __init__(self) -> None:
        count = len(PISTON_NAMES)
        # per piston: (t_s, measured mm, direction of its target) when its window began
        self._anchor: list[tuple[float, float, float] | None] = [None] * count
        self._stuck = [False] * count

    def stuck(self) -> tuple[int, ...]:
        """The indices (FL 0, BL 1, BR 2, FR 3) of the pistons judged not to follow."""
        return tuple(i for i, s in enumerate(self._stuck) if s)

    def names(self) -> str:
        """The stuck pistons' names, e.g. "BL" or "BL, FR" ("" when none)."""
        return ", ".join(PISTON_NAMES[i] for i in self.stuck())

    def update(self, t_s: float, frame: SensorFrame, command: PistonCommand | None,
               config: FollowConfig) -> tuple[int, ...]:
        """Judge one frame against the command that was in force while it was sampled.

        Args:
            t_s: vehicle time of the frame, s.
            frame: the MCU's frame (its measured pistons and status).
            command: the last command sent (None before the first).
            config: the thresholds.

        Returns:
            The indices of the pistons that do not follow, now.
        """
        driven = (
            command is not None
            and config.window_s > 0.0
            and bool(command.flags & CommandFlags.ARMED)
            and not command.flags & CommandFlags.HOLD
            and not frame.status & McuStatus.WATCHDOG_SURFACING
        )
        for index in range(len(PISTON_NAMES)):
            measured = frame.piston_mm[index]
            if not driven or command is None or not math.isfinite(measured):
                self._anchor[index] = None
                continue
            self._judge(index, t_s, measured, command.target_mm[index], config)
        return self.stuck()

    def _judge(self, index: int, t_s: float, measured_mm: float, target_mm: float,
               config: FollowConfig) -> None:
        error_mm = target_mm - measured_mm
        if abs(error_mm) <= config.band_mm:
            self._anchor[index] = None
            self._stuck[index] = False
            return
        direction = 1.0 if error_mm > 0.0 else -1.0
        anchor = self._anchor[index]
        if anchor is None or anchor[2] != direction:
            self._anchor[index] = (t_s, measured_mm, direction)  # the window starts now
            return
        if (measured_mm - anchor[1]) * direction >= config.progress_mm:
            self._anchor[index] = (t_s, measured_mm, direction)
            self._stuck[index] = False
        elif t_s - anchor[0] >= config.window_s - 1e-9:
            self._stuck[index] = True


@dataclass(frozen=True, slots=True)
class HardwareFindings:
    """What the checks found at the latest frame (part of `core.health.Health`).

    Attributes:
        depth_stuck: the Bar30 is judged stuck.
        imu_stuck: the BNO055 is judged stuck.
        pistons_stuck: the pistons (0..3, FL BL BR FR) judged not to follow their command.
    """

    depth_stuck: bool = False
    imu_stuck: bool = False
    pistons_stuck: tuple[int, ...] = ()


NO_FINDINGS = HardwareFindings()


class HardwareChecks:
    """Every check of this module on one vehicle's frames: `rebase` each frame as it arrives,
    `update` once its estimate exists, `findings` for the health of now."""

    def __init__(self) -> None:
        self.clock = McuClock()
        self._depth = StuckDetector("depth sensor")
        self._imu = StuckDetector("IMU")
        self._pistons = PistonFollowDetector()

    def rebase(self, frame: SensorFrame) -> tuple[SensorFrame, McuReboot | None]:
        """The frame on the vehicle's continuous clock, and the MCU reboot it shows."""
        return self.clock.rebase(frame)

    def update(self, t_s: float, frame: SensorFrame, command: PistonCommand | None, *,
               stuck_s: float, follow: FollowConfig) -> HardwareFindings:
        """Judge one frame (vehicle time `t_s`, s) against the command in force while it was
        sampled; `stuck_s` is FS_STUCK_TIME (0: off)."""
        self._depth.update(t_s, frame.tick, pressure_channels(frame), stuck_s)
        self._imu.update(t_s, frame.tick, imu_channels(frame), stuck_s)
        self._pistons.update(t_s, frame, command, follow)
        return self.findings()

    def findings(self) -> HardwareFindings:
        """The findings as of the latest frame."""
        return HardwareFindings(self._depth.stuck, self._imu.stuck, self._pistons.stuck())
