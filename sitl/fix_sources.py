"""Simulated external position fixes: what a companion computer would send the autopilot.

`--fixes apriltag`: an upward-looking camera on the tank floor tracking a tag under the vehicle
(the paper's set-up): 10 Hz, 2 cm 1-sigma per axis, no latency worth modelling, and only while
the vehicle is inside the camera's view, a tank-sized volume (1.5 x 1.5 x 3 m by default).
`--fixes usbl`: a topside USBL: 1 Hz, 0.3 m 1-sigma per axis, each fix delivered 1 s after the
instant it measures. `--fixes none`: nothing (dead reckoning alone).

A source measures the plant's true position, adds Gaussian noise from its own generator, and
hands the fix over once its latency has passed; the fix carries the time it was measured at,
in vehicle time (the MCU clock the autopilot runs on), so the autopilot places it in the past.
The fix frame is the plant's NED frame moved so that the start is at `start_m` (for the
AprilTag camera, the tank's corner is the origin and the vehicle starts in the middle), so that
the autopilot's frame is the sources' and not the start point.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class FixSourceSpec:
    """One kind of fix source.

    Attributes:
        name: as on the command line.
        rate_hz: fixes per second.
        noise_sd_m: 1-sigma noise per horizontal axis (m).
        latency_s: from measuring to delivering (s).
        volume_m: (north, east, depth) extent in which fixes exist, from the fix frame's origin
            (m); None everywhere.
        start_m: where the plant's origin (the vehicle's start) is in the fix frame (m).
    """

    name: str
    rate_hz: float
    noise_sd_m: float
    latency_s: float
    volume_m: tuple[float, float, float] | None = None
    start_m: tuple[float, float] = (0.0, 0.0)


SOURCES: dict[str, FixSourceSpec | None] = {
    "apriltag": FixSourceSpec("apriltag", 10.0, 0.02, 0.0, (1.5, 1.5, 3.0), (0.75, 0.75)),
    "usbl": FixSourceSpec("usbl", 1.0, 0.3, 1.0),
    "none": None,
}
"""The `--fixes` choices."""


@dataclass(frozen=True, slots=True)
class SimulatedFix:
    """One fix as a source would send it.

    Attributes:
        t_s: vehicle time the position was measured at (s).
        north_m, east_m, depth_m: measured position in the fix frame (m).
        sd_m: the source's claimed 1-sigma per horizontal axis (m).
    """

    t_s: float
    north_m: float
    east_m: float
    depth_m: float
    sd_m: float


class FixSource:
    """A source sampling the truth at its rate and delivering after its latency."""

    def __init__(self, spec: FixSourceSpec, *, seed: int) -> None:
        """Args:
            spec: rate, noise, latency, volume and start.
            seed: the seed of its noise.
        """
        self._spec = spec
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._offset = spec.start_m
        self._next_s = 0.0
        self._pending: deque[tuple[float, SimulatedFix]] = deque()

    @property
    def spec(self) -> FixSourceSpec:
        """What kind of source this is."""
        return self._spec

    def sample(self, t_s: float, north_m: float, east_m: float, depth_m: float
               ) -> list[SimulatedFix]:
        """Give the source the truth at `t_s` (call every tick); returns the fixes due now.

        Args:
            t_s: vehicle time (s).
            north_m, east_m, depth_m: the plant's true position, NED (m).

        Returns:
            The fixes whose latency has passed, in the fix frame.
        """
        spec = self._spec
        if t_s >= self._next_s:
            self._next_s = max(self._next_s + 1.0 / spec.rate_hz, t_s)
            north, east = north_m + self._offset[0], east_m + self._offset[1]
            if self._inside(north, east, depth_m):
                noise = self._rng.normal(0.0, spec.noise_sd_m, 2)
                fix = SimulatedFix(t_s, north + float(noise[0]), east + float(noise[1]),
                                   depth_m, spec.noise_sd_m)
                self._pending.append((t_s + spec.latency_s, fix))
        due: list[SimulatedFix] = []
        while self._pending and self._pending[0][0] <= t_s + 1e-9:
            due.append(self._pending.popleft()[1])
        return due

    def _inside(self, north: float, east: float, depth: float) -> bool:
        volume = self._spec.volume_m
        if volume is None:
            return True
        return 0.0 <= north <= volume[0] and 0.0 <= east <= volume[1] and 0.0 <= depth <= volume[2]


def fix_source(name: str, *, seed: int) -> FixSource | None:
    """The source `--fixes NAME` means (None for "none").

    Raises:
        ValueError: an unknown name.
    """
    if name not in SOURCES:
        raise ValueError(f"unknown fix source {name!r}: choose from {', '.join(SOURCES)}")
    spec = SOURCES[name]
    return None if spec is None else FixSource(spec, seed=seed)

