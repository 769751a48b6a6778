"""Navigation missions flown closed loop, with simulated fixes handed to the core.

`NavLoop` is a MissionLoop whose plant may have a water current and whose core is given the
fixes of a `sitl.fix_sources` source (as the GCS endpoint hands them over: a Fix at the time it
was measured). It records per tick the truth in the fix frame and the core's estimate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from autopilot.core.mission_items import LOCAL_SCALE, Frame, MissionCommand
from autopilot.core.position import Fix, FixSource
from autopilot.core.state import MissionItem
from autopilot.model.vehicle import load_vehicle
from sitl.fix_sources import fix_source
from sitl.plant import PlantConfig
from sitl.simulated_mcu import SimulatedMcu
from tests.closed_loop.harness import PERTURBED
from tests.closed_loop.mission_loop import MissionLoop


def waypoint(seq: int, north_m: float, east_m: float, depth_m: float, *,
             acceptance_m: float = 0.0, hold_s: float = 0.0) -> MissionItem:
    """NAV_WAYPOINT in MAV_FRAME_LOCAL_NED (x, y as MISSION_ITEM_INT carries them)."""
    return MissionItem(seq, Frame.LOCAL_NED, MissionCommand.NAV_WAYPOINT, int(seq == 0), 1,
                       hold_s, acceptance_m, 0.0, math.nan, round(north_m * LOCAL_SCALE),
                       round(east_m * LOCAL_SCALE), depth_m)


@dataclass(frozen=True, slots=True)
class NavRow:
    """Columns of NavLoop.track()."""

    T = 0
    TRUE_N = 1
    TRUE_E = 2
    EST_N = 3
    EST_E = 4
    SD_N = 5
    SD_E = 6
    SEQ = 7
    ENERGY = 8
    DEPTH = 9


class NavLoop(MissionLoop):
    """A MissionLoop with a current, fixes, and the horizontal track recorded."""

    def __init__(self, items: Sequence[MissionItem], *, fixes: str, seed: int = 1,
                 current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 params: dict[str, float] | None = None) -> None:
        super().__init__(items, perturbation=PERTURBED, params=params, seed=seed)
        self.mcu = SimulatedMcu(
            load_vehicle(), PlantConfig(perturbation=PERTURBED, floor_depth_m=None,
                                        current_ned_m_s=current_ned_m_s),
            seed=seed, pistons_mm=(100.0, 100.0, 100.0, 100.0))
        self.boot_depth_m = self.mcu.state.depth_m
        self.source = fix_source(fixes, seed=seed + 1000)
        self.offset = (0.0, 0.0) if self.source is None else self.source.spec.start_m
        self.track_: list[tuple[float, ...]] = []
        self.verdicts: list[str] = []

    def _tick(self) -> None:
        super()._tick()
        state = self.mcu.state
        north, east = state.eta[0] + self.offset[0], state.eta[1] + self.offset[1]
        if self.source is not None:
            for fix in self.source.sample(state.t_s, state.eta[0], state.eta[1], state.eta[2]):
                verdict = self.autopilot.position_fix(Fix(
                    fix.t_s, fix.north_m, fix.east_m, fix.sd_m, fix.sd_m, FixSource.VISION))
                self.verdicts.append(verdict.name)
        position = self.autopilot.status().position
        if position is None:
            return
        est = position.estimate
        self.track_.append((state.t_s, north, east, est.north_m, est.east_m, est.north_sd_m,
                            est.east_sd_m, self.autopilot.status().mission_current,
                            sum(p.energy_j for p in state.pistons),
                            state.depth_m - self.boot_depth_m))

    def track(self) -> NDArray[np.float64]:
        """Columns NavRow.*: time, truth and estimate (fix frame), 1-sigma, current item,
        piston energy (J), true depth (core frame)."""
        return np.array(self.track_)
