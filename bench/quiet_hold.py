"""The quiet hold's trade-off: depth error against piston duty for a sweep of its settings.

    PYTHONPATH=. .venv/bin/python -m bench.quiet_hold [--png docs/quiet-hold.png] [--hold 180]
    PYTHONPATH=. .venv/bin/python -m bench.quiet_hold --seeds 1,2,3,4 [--hold 150]

Each setting flies the same hold on the same plant (tests.closed_loop.harness.PERTURBED, seed
1, lockstep): the default controller (CTRL_TYPE 2), booted at rest 0.6 m down a little off
neutral, ALT_HOLD 5 cm deeper, 25 s to get there, then `--hold` seconds measured from the
plant's truth: the share of ticks with a piston moving, the travel of the four (mm/min), the
depth error's RMS and largest value, the pistons' energy per hour of hold (the plant's P16
current model). The sweep: HOLD_INTERVAL at the default deadband, HOLD_DBAND at the default
interval, the hover latch alone (HOLD_DBAND 0) and the controller alone (HOVER_BAND 0: CTRL_TYPE
2 in control all the time, the tight hold). The settings run two at a time in worker processes;
the wall time and the load average are printed with the figures. `--seeds` flies the default
setting only, once per plant seed (the Bar30's noise and the plant's draws), instead of the sweep.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.core.state import Mode
from tests.closed_loop.harness import Loop

NEUTRAL_MM = 81.4
"""The perturbed plant's neutral stroke (docs/control.md)."""
TARGET_M = 0.05
SETTLE_S = 25.0

SWEEP: tuple[tuple[str, dict[str, float]], ...] = (
    ("default (HOLD_INTERVAL 10 s, HOLD_DBAND 1 cm)", {}),
    ("HOLD_INTERVAL 3 s", {"HOLD_INTERVAL": 3.0}),
    ("HOLD_INTERVAL 5 s", {"HOLD_INTERVAL": 5.0}),
    ("HOLD_INTERVAL 20 s", {"HOLD_INTERVAL": 20.0}),
    ("HOLD_INTERVAL 40 s", {"HOLD_INTERVAL": 40.0}),
    ("HOLD_DBAND 0.5 cm", {"HOLD_DBAND": 0.005}),
    ("HOLD_DBAND 2 cm", {"HOLD_DBAND": 0.02}),
    ("latch alone (HOLD_DBAND 0)", {"HOLD_DBAND": 0.0}),
    ("controller alone (HOVER_BAND 0)", {"HOVER_BAND": 0.0, "HOLD_DBAND": 0.0}),
)
"""(label, parameters) of each setting; in the PNG each point is its number in this list."""


@dataclass(frozen=True, slots=True)
class Figures:
    """One setting's hold."""

    label: str
    moving_pct: float
    travel_mm_min: float
    rms_mm: float
    max_mm: float
    energy_j_h: float


def fly(label: str, params: dict[str, float], hold_s: float, seed: int = 1) -> Figures:
    """One setting's hold on the plant of `seed`, measured from the truth."""
    loop = Loop(params=params, start_depth_m=0.6, pistons_mm=(NEUTRAL_MM + 0.5,) * 4, seed=seed)
    loop.run(5.0)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=TARGET_M).accepted
    loop.run(SETTLE_S)
    t0 = loop.truth[-1][0]
    energy_before_j = sum(p.energy_j for p in loop.mcu.state.pistons)
    loop.run(hold_s)
    rows = loop.segment(t0, t0 + hold_s + 1.0)
    energy_j = sum(p.energy_j for p in loop.mcu.state.pistons) - energy_before_j
    error = rows[:, 1] - TARGET_M
    return Figures(label, 100.0 * float(np.mean(np.diff(rows[:, 4]) > 1e-9)),
                   float(rows[-1, 4] - rows[0, 4]) / (hold_s / 60.0),
                   1000.0 * float(np.sqrt(np.mean(error ** 2))),
                   1000.0 * float(np.max(np.abs(error))), energy_j * 3600.0 / hold_s)


def draw(figures: list[Figures], path: Path) -> None:
    """Depth error (RMS and largest) against the share of ticks with a piston moving."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, key) = plt.subplots(1, 2, figsize=(11.0, 5.0), width_ratios=(3, 2))
    for number, f in enumerate(figures, 1):
        ax.plot(f.moving_pct, f.rms_mm, "o", color="tab:blue")
        ax.plot(f.moving_pct, f.max_mm, "^", color="tab:red")
        ax.vlines(f.moving_pct, f.rms_mm, f.max_mm, color="0.8", zorder=0)
        ax.annotate(str(number), (f.moving_pct, f.max_mm), textcoords="offset points",
                    xytext=(-3 + 9 * (number % 2), 5), fontsize=8)
    key.axis("off")
    key.text(0.0, 1.0, "\n".join(
        f"{number}. {f.label}\n    {f.moving_pct:.2f} % of ticks, {f.travel_mm_min:.1f} mm/min, "
        f"{f.energy_j_h:.0f} J/h" for number, f in enumerate(figures, 1)),
        va="top", fontsize=8, family="monospace")
    ax.plot([], [], "o", color="tab:blue", label="depth error RMS")
    ax.plot([], [], "^", color="tab:red", label="largest depth error")
    ax.axhline(30.0, color="tab:red", linestyle=":", linewidth=1.0, label="target: within 3 cm")
    ax.axvline(2.0, color="tab:green", linestyle=":", linewidth=1.0,
               label="target: moving <= 2 % of ticks")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("ticks with a piston moving (%)")
    ax.set_ylabel("depth error (mm)")
    ax.set_title("Quiet hold: depth error against piston duty\n(CTRL_TYPE 2, perturbed plant)",
                 fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Fly the sweep, print the table, draw the PNG."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--png", type=Path, help="draw the trade-off into this PNG")
    parser.add_argument("--hold", type=float, default=180.0, help="seconds of hold measured")
    parser.add_argument("--seeds", default="",
                        help="comma-separated plant seeds: the default setting on each, no sweep")
    args = parser.parse_args()
    seeds = [int(text) for text in args.seeds.split(",") if text.strip()]
    jobs = ([(f"default, seed {seed}", {}, seed) for seed in seeds] if seeds
            else [(label, params, 1) for label, params in SWEEP])
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:
        futures = [pool.submit(fly, label, params, args.hold, seed)
                   for label, params, seed in jobs]
        figures = [f.result() for f in futures]
    wall_s = time.perf_counter() - start
    print(f"hold {args.hold:g} s at {TARGET_M} m on the perturbed plant, CTRL_TYPE 2; "
          f"{wall_s:.0f} s wall, load average {os.getloadavg()[0]:.1f}")
    print("| setting | pistons moving | travel | depth RMS | largest error | piston energy |")
    print("| --- | --- | --- | --- | --- | --- |")
    for f in figures:
        print(f"| {f.label} | {f.moving_pct:.2f} % | {f.travel_mm_min:.1f} mm/min | "
              f"{f.rms_mm:.1f} mm | {f.max_mm:.1f} mm | {f.energy_j_h:.0f} J/h |")
    if args.png is not None and not seeds:
        draw(figures, args.png)
        print(f"drawn: {args.png}")


if __name__ == "__main__":
    main()
