"""The quiet hold closed loop: at the default settings, on the perturbed plant, the default
controller's hold meets issue 12's target (pistons moving in at most 2 % of the ticks, at most
5 mm/min of travel, depth within +-3 cm). bench/quiet_hold.py sweeps the settings."""

from __future__ import annotations

import numpy as np

from autopilot.core.state import Mode
from tests.closed_loop.harness import Loop

NEUTRAL_MM = 81.4
"""The perturbed plant's neutral stroke (docs/control.md)."""


def test_the_default_hold_is_quiet_on_the_perturbed_plant() -> None:
    # Booted at rest 0.6 m down (its depth zero), a little off neutral, asked to hold 5 cm
    # deeper: after the move and the settling, 90 s of hold.
    loop = Loop(start_depth_m=0.6, pistons_mm=(NEUTRAL_MM + 0.5,) * 4)
    loop.run(5.0)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=0.05).accepted
    loop.run(25.0)
    t0 = loop.truth[-1][0]
    loop.run(90.0)
    rows = loop.segment(t0, t0 + 91.0)
    moving = np.diff(rows[:, 4]) > 1e-9
    travel_mm_min = (rows[-1, 4] - rows[0, 4]) / 1.5
    error = rows[:, 1] - 0.05
    assert np.mean(moving) <= 0.02, f"pistons moving in {100 * np.mean(moving):.1f} % of ticks"
    assert travel_mm_min <= 5.0
    assert np.max(np.abs(error)) <= 0.03
    assert loop.autopilot.status().mode is Mode.ALT_HOLD
