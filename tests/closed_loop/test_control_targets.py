"""CTRL_TYPE 2 against issue 12's targets on the perturbed plant (harness.PERTURBED), lockstep.

The paper's step, 0.17 m -> 0.58 m and back, after a dive from the surface: settling within 3 cm
in at most 1.2 x the minimum time the pistons allow for the same move on the same plant
(PAPER_STEP_BOUND_S, checked against sitl.bound in tests/sim/test_bound.py), overshoot at most
2 cm, roll and pitch within +-0.5 degree while the depth changes, and depth RMS at most 5 mm over
the last 10 s of each hold; from the surface, the same settling and roll and pitch once the
vehicle is under the water. docs/control.md has the same figures beside both baselines.

The RMS target is the tight hold's, a setting: HOVER_BAND 0, CTRL_TYPE 2 in control all the time.
At the default the quiet hold takes over at a steady hold (tests/closed_loop/test_quiet_hold.py:
pistons still, about 1 cm RMS); docs/control.md says why one setting cannot have both.
"""

from __future__ import annotations

import numpy as np

from autopilot.core.state import Mode
from tests.closed_loop.harness import PAPER_STEP_BOUND_S, SURFACE_MOVE_BOUND_S, Loop, settling

BOOT_S = 5.0
DIVE_S = 30.0
STEP_S = 25.0


def test_paper_step_near_the_physical_limit() -> None:
    loop = Loop(params={"HOVER_BAND": 0.0})  # the default controller, the tight hold
    loop.run(BOOT_S)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=0.17).accepted
    loop.run(DIVE_S)
    dive = settling(loop.segment(BOOT_S, BOOT_S + DIVE_S), 1, 0.17, 0.0, 0.03, tail_s=10.0)
    assert dive.overshoot <= 0.02 and dive.rms_error <= 0.005, dive
    t0 = BOOT_S + DIVE_S
    for target, start in ((0.58, 0.17), (0.17, 0.58)):
        assert loop.autopilot.set_guided_target(depth_m=target).accepted
        loop.run(STEP_S)
        rows = loop.segment(t0, t0 + STEP_S)
        figures = settling(rows, 1, target, start, 0.03, tail_s=10.0)
        assert figures.settling_s <= 1.2 * PAPER_STEP_BOUND_S, figures
        assert figures.overshoot <= 0.02, figures
        assert figures.rms_error <= 0.005, figures
        moving = rows[rows[:, 0] <= t0 + figures.settling_s]
        assert np.max(np.abs(moving[:, 2:4])) <= 0.5, "roll or pitch while the depth changes"
        t0 += STEP_S


def test_from_the_surface_level_once_under_the_water_and_near_the_limit() -> None:
    # The PERTURBED plant floats 0.9 degree nose-up, its trim moment against the foam's sliver
    # out of the water. The depth used to take all the pistons' speed leaving the surface, the
    # pitch PID wound up meanwhile, and its differential came all at once as the descent braked:
    # 2.55 degrees. Now the command shares the speed (autopilot.core.rate_allocation) and the
    # differential is there from the surface on.
    loop = Loop()
    loop.run(BOOT_S)
    loop.arm(Mode.ALT_HOLD)
    assert loop.autopilot.set_guided_target(depth_m=0.5).accepted
    loop.run(22.0)
    figures = settling(loop.segment(BOOT_S, BOOT_S + 22.0), 1, 0.5, 0.0, 0.03, tail_s=2.0)
    assert figures.settling_s <= 1.2 * SURFACE_MOVE_BOUND_S, figures
    assert figures.submerged_tilt_deg <= 0.5, figures
    assert figures.max_tilt_deg < 1.0, "the floating attitude, 0.92 degree, and no more"
