"""The sensor and link health of one tick, judged once and used by arming, failsafes and modes.

A sample is fresh while its age is at most the timeout (FS_IMU_TIMEOUT, FS_DEPTH_TIMEOUT): the
freshness check is `fresh`, written here only. The MCU link's state is `McuLinkState`: up once a
frame has arrived, down from the runtime's wall-clock watchdog report until the next frame. What
the hardware checks found (a stuck sensor, a piston not following: `core.hardware_checks`) is
part of the health too; a stuck depth sensor or IMU is not usable, however fresh its samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.core.estimation import Estimate
from autopilot.core.hardware_checks import NO_FINDINGS, HardwareFindings


@dataclass(frozen=True, slots=True)
class Freshness:
    """How old a sample may be and still count (FS_IMU_TIMEOUT, FS_DEPTH_TIMEOUT), s."""

    imu_timeout_s: float
    depth_timeout_s: float


@dataclass(frozen=True, slots=True)
class Health:
    """The health of one moment.

    Attributes:
        imu_fresh: the last valid IMU sample is recent enough (the attitude is usable).
        depth_fresh: the last valid depth sample is recent enough (the depth is usable).
        mcu_link_up: a frame has arrived and the watchdog has not reported the link silent.
        hardware: what the hardware checks found (stuck sensors, pistons not following).
    """

    imu_fresh: bool
    depth_fresh: bool
    mcu_link_up: bool
    hardware: HardwareFindings = NO_FINDINGS

    @property
    def imu_usable(self) -> bool:
        """Fresh and not stuck: the attitude can be controlled on."""
        return self.imu_fresh and not self.hardware.imu_stuck

    @property
    def depth_usable(self) -> bool:
        """Fresh and not stuck: the depth can be controlled on."""
        return self.depth_fresh and not self.hardware.depth_stuck


def fresh(age_s: float, timeout_s: float) -> bool:
    """A sample `age_s` old still counts under `timeout_s`."""
    return age_s <= timeout_s


def assess(estimate: Estimate | None, mcu_link_up: bool, limits: Freshness,
           hardware: HardwareFindings = NO_FINDINGS) -> Health:
    """The health given the latest estimate (None before the first frame: nothing fresh) and
    what the hardware checks found."""
    imu_age_s = math.inf if estimate is None else estimate.imu_age_s
    depth_age_s = math.inf if estimate is None else estimate.depth_age_s
    return Health(
        imu_fresh=fresh(imu_age_s, limits.imu_timeout_s),
        depth_fresh=fresh(depth_age_s, limits.depth_timeout_s),
        mcu_link_up=mcu_link_up,
        hardware=hardware,
    )


class McuLinkState:
    """Whether the MCU link is up: frames seen, and no watchdog report since the last one."""

    def __init__(self) -> None:
        self._frames_seen = False
        self._lost = False

    @property
    def up(self) -> bool:
        """A frame has arrived and the link has not been reported silent since."""
        return self._frames_seen and not self._lost

    def frame_arrived(self) -> None:
        """A sensor frame arrived: the link is up."""
        self._frames_seen = True
        self._lost = False

    def lost(self) -> None:
        """The runtime's watchdog found the link silent."""
        self._lost = True

    def restored(self) -> None:
        """The runtime's watchdog sees frames again."""
        self._lost = False
