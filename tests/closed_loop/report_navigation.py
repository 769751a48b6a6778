"""Print the navigation figures of docs/navigation.md and draw its track plot (not a test).

    .venv/bin/python -m tests.closed_loop.report_navigation [--plot docs/navigation-track.png]

Three flights by the core on the perturbed SimulatedMcu (tests/closed_loop/nav_loop.py), the
fixes of `sitl.fix_sources` handed to the core at their own times as the GCS endpoint does:

- tank: `--fixes apriltag`, the 4-waypoint square of 1 m sides inside the 1.5 x 1.5 x 3 m tank
  (corners 0.25 m from the walls, the vehicle starting in the middle), yo 0.5 .. 2 m,
  acceptance 0.1 m;
- usbl: `--fixes usbl` in open water with a 2 cm/s current across the leg, one 10 m leg;
- none: the same leg, no fixes, NAV_DR_ENABLE 1, no current (and once more with the current).

For each: time, the true distance to each waypoint when it was reached, the estimate's largest
and RMS error against the truth, the 1-sigma the estimate claimed at the end, piston energy
(all four pistons) per metre travelled over the ground.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.core.mission_items import LOCAL_SCALE
from tests.closed_loop.nav_loop import NavLoop, NavRow, waypoint

TANK_SQUARE = ((0.25, 0.25), (1.25, 0.25), (1.25, 1.25), (0.25, 1.25), (0.25, 0.25))
LEG_M = 10.0
CURRENT_M_S = (0.0, 0.02, 0.0)  # across the leg, east
LIMIT_S = 3000.0


@dataclass(frozen=True, slots=True)
class Flight:
    """One flight's figures (see the module docstring)."""

    name: str
    duration_s: float
    reached_m: tuple[float, ...]
    estimate_max_m: float
    estimate_rms_m: float
    end_error_m: float
    end_estimate_error_m: float
    claimed_sd_m: float
    path_m: float
    energy_j: float
    loop: NavLoop

    @property
    def energy_per_m(self) -> float:
        """Piston energy per metre over the ground (J/m)."""
        return self.energy_j / self.path_m if self.path_m > 0 else math.nan


def flight(name: str, points: tuple[tuple[float, float], ...], depth_m: float, *, fixes: str,
           acceptance_m: float, current: tuple[float, float, float] = (0.0, 0.0, 0.0),
           params: dict[str, float] | None = None, seed: int = 1) -> Flight:
    """Fly waypoints at `points` (fix frame, m) and work out the figures."""
    items = tuple(waypoint(i, n, e, depth_m, acceptance_m=acceptance_m)
                  for i, (n, e) in enumerate(points))
    loop = NavLoop(items, fixes=fixes, seed=seed, current_ned_m_s=current, params=params)
    loop.start()
    loop.fly(LIMIT_S)
    track = loop.track()
    start = np.searchsorted(track[:, NavRow.T], 5.0)
    flown = track[start:]
    error = np.hypot(flown[:, NavRow.TRUE_N] - flown[:, NavRow.EST_N],
                     flown[:, NavRow.TRUE_E] - flown[:, NavRow.EST_E])
    reached = []
    for t_s, seq in loop.reached:
        row = track[min(np.searchsorted(track[:, NavRow.T], t_s), len(track) - 1)]
        north, east = items[seq].x / LOCAL_SCALE, items[seq].y / LOCAL_SCALE
        reached.append(math.hypot(row[NavRow.TRUE_N] - north, row[NavRow.TRUE_E] - east))
    last = flown[-1]
    goal = points[-1]
    steps = np.hypot(np.diff(flown[:, NavRow.TRUE_N]), np.diff(flown[:, NavRow.TRUE_E]))
    return Flight(
        name=name, duration_s=float(last[NavRow.T] - flown[0, NavRow.T]),
        reached_m=tuple(reached), estimate_max_m=float(np.max(error)),
        estimate_rms_m=float(np.sqrt(np.mean(error ** 2))),
        end_error_m=math.hypot(last[NavRow.TRUE_N] - goal[0], last[NavRow.TRUE_E] - goal[1]),
        end_estimate_error_m=float(error[-1]),
        claimed_sd_m=math.hypot(last[NavRow.SD_N], last[NavRow.SD_E]),
        path_m=float(np.sum(steps)), energy_j=float(last[NavRow.ENERGY] - flown[0, NavRow.ENERGY]),
        loop=loop,
    )


def flights() -> list[Flight]:
    """The flights of the module docstring."""
    leg = ((LEG_M, 0.0),)
    dead_reckoning = {"NAV_DR_ENABLE": 1.0}
    return [
        flight("tank, apriltag", TANK_SQUARE, 2.0, fixes="apriltag", acceptance_m=0.1),
        flight("10 m leg, usbl, 2 cm/s current", leg, 3.0, fixes="usbl", acceptance_m=0.3,
               current=CURRENT_M_S),
        flight("10 m leg, no fixes", leg, 3.0, fixes="none", acceptance_m=0.3,
               params=dead_reckoning),
        flight("10 m leg, no fixes, 2 cm/s current", leg, 3.0, fixes="none", acceptance_m=0.3,
               params=dead_reckoning, current=CURRENT_M_S),
    ]


def plot(result: Flight, path: Path) -> None:
    """The planned, estimated and true horizontal tracks of one flight, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    track = result.loop.track()
    items = result.loop.items
    figure, axes = plt.subplots(figsize=(6.0, 6.0))
    start = (track[0, NavRow.TRUE_N], track[0, NavRow.TRUE_E])
    planned = [start] + [(i.x / LOCAL_SCALE, i.y / LOCAL_SCALE) for i in items]
    axes.plot([p[1] for p in planned], [p[0] for p in planned], "k--", label="planned")
    axes.plot(track[:, NavRow.TRUE_E], track[:, NavRow.TRUE_N], "C0", label="true")
    axes.plot(track[:, NavRow.EST_E], track[:, NavRow.EST_N], "C1", lw=0.8, label="estimated")
    for item in items:
        circle = plt.Circle((item.y / LOCAL_SCALE, item.x / LOCAL_SCALE), item.param2,
                            fill=False, color="C2")
        axes.add_patch(circle)
    axes.set_xlabel("east (m)")
    axes.set_ylabel("north (m)")
    axes.set_aspect("equal")
    axes.set_title(f"{result.name}: {result.duration_s:.0f} s")
    axes.legend(loc="best")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main() -> None:
    """Fly, print the table, draw the plot."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--plot", type=Path, help="write the tank flight's track plot here")
    args = parser.parse_args()
    results = flights()
    print("| flight | time s | waypoints reached at (true) m | estimate max / RMS error m | "
          "end error m | estimate error / claimed 1-sigma at the end m | path m | energy J/m |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        reached = ", ".join(f"{d:.3f}" for d in r.reached_m) or "not reached"
        print(f"| {r.name} | {r.duration_s:.0f} | {reached} | {r.estimate_max_m:.3f} / "
              f"{r.estimate_rms_m:.3f} | {r.end_error_m:.3f} | {r.end_estimate_error_m:.3f} / "
              f"{r.claimed_sd_m:.3f} | {r.path_m:.2f} | {r.energy_per_m:.1f} |")
    if args.plot is not None:
        plot(results[0], args.plot)


if __name__ == "__main__":
    main()
