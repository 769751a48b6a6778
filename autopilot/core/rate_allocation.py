"""Sharing the pistons' speed between depth and attitude (CTRL_TYPE 2, at the surface).

The RC boards run a piston at full speed towards any target more than their deadband away, so a
command's strokes are only a position: how fast each piston gets there is not in it. When the
depth asks for more than the pistons' speed (leaving the surface, the start of a depth change),
all four run at full speed together, the differential that roll and pitch asked for is not
there until the first of them arrives, and then it comes all at once, wound up meanwhile: from
the surface on the perturbed plant that was a 2.5 degree swing as the descent braked.

At the surface (`autopilot.core.closed_loop` uses it until the vehicle is SURFACED_ABOVE_M
under), while the depth wants more than the pistons' speed, `shared_command` gives every piston a
command that moves no faster than the piston can follow, and splits that speed: the attitude's
part of the move (everything but the depth column) gets what it needs up to all of it, but
never less than `attitude_share` of it; the depth column gets the rest. The pistons then
follow the command (the board's deadband makes them move in short runs at full speed, on
average at the command's speed), so the differential is built while the depth moves, and the
attitude PIDs' anti-windup sees what was not delivered (`control.blocked_axes` of the shared
command). Otherwise (a planned depth change keeps within
HV_MARGIN of the speed, a hold within much less) the allocation's strokes go out as they are.

Under the water the allocation's strokes go out as they are and the roll and pitch integrators
hold while the pistons have not delivered the moment asked for (`closed_loop`): sharing there
too left a vehicle that starts under the surface tilted by its trim moment with only
HV_ATT_SHARE of the speed to level with while the depth ran flat out (over 20 campaign plants
the largest tilt rose from 4.8 to 5.4 degrees at the median).

A demand is a rate: the attitude's, its remaining move over `RATE_TIME_S` (so sensor noise in
the PIDs' output, a few hundredths of a mm a tick, takes a few % of the speed, not all of it);
the depth column's, all of its remaining move within one tick. The command never leads a
piston by more than `LEAD_MM` (a piston slower than the model says, or a quiet hold's step,
does not leave the command running away from it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.core.control import FloatArray
from autopilot.core.heave import extending_speed_mm_s
from autopilot.model.piston_power import speed_mm_s, water_load_n
from autopilot.model.vehicle import VehicleModel

RATE_TIME_S = 0.1
"""The attitude's part of a move is asked for at its remaining size over this (s)."""

LEAD_MM = 1.5
"""The command is kept within this of each piston's measured position before it moves on
(mm): more than the RC board's 0.3 mm deadband, so that a piston asked to move starts, and more
than the follow check's band (`hardware_checks.FollowConfig.band_mm`, 1 mm), so that a jammed
piston's command gets far enough from it to be judged not following."""


@dataclass(frozen=True, slots=True)
class PistonSpeed:
    """How fast the pistons move now (mm/s): extending (against the water's load) and
    retracting."""

    extend_mm_s: float
    retract_mm_s: float


def piston_speed(vehicle: VehicleModel, rho_kg_m3: float, depth_m: float) -> PistonSpeed:
    """The pistons' speed at this depth as the vehicle file has it: extending against the
    water's load (at least 0.1 mm/s), retracting at the no-load speed."""
    load_n = water_load_n(vehicle.pistons[0], rho_kg_m3, depth_m)
    return PistonSpeed(extending_speed_mm_s(vehicle, rho_kg_m3, depth_m),
                       speed_mm_s(vehicle.actuator, load_n, extending=False))


def shared_command(previous_mm: FloatArray, known_mm: FloatArray, wanted_mm: FloatArray,
                   depth_column: FloatArray, speed: PistonSpeed, attitude_share: float,
                   dt_s: float, lower_mm: FloatArray, upper_mm: FloatArray) -> FloatArray:
    """The strokes to command this tick on the way to `wanted_mm`.

    Args:
        previous_mm: the command sent last tick (4,).
        known_mm: where the pistons are (4,).
        wanted_mm: the allocation's strokes (4,).
        depth_column: the mixer's depth column (4,), entries +-1.
        speed: the pistons' speed.
        attitude_share: the least share of the speed the attitude gets when it needs it (0..1).
        dt_s: the tick (s); 0 keeps the previous command (within LEAD_MM of the pistons).
        lower_mm: stroke lower bounds (4,).
        upper_mm: stroke upper bounds (4,).

    Returns:
        The command (4,), within the stroke.
    """
    base = np.clip(previous_mm, known_mm - LEAD_MM, known_mm + LEAD_MM)
    move = wanted_mm - base
    depth = float(depth_column @ move) / float(depth_column @ depth_column)
    attitude = move - depth * depth_column
    up, down = speed.extend_mm_s, speed.retract_mm_s
    slowest = min(up, down)
    if dt_s > 0.0 and abs(depth) <= slowest * dt_s:  # the depth does not want all the speed
        within: FloatArray = np.clip(wanted_mm, lower_mm, upper_mm)
        return within
    depth_rate = depth / dt_s if dt_s > 0.0 else 0.0
    attitude_rate = attitude / RATE_TIME_S
    room = max(attitude_share * slowest, slowest - min(abs(depth_rate), slowest))
    largest = float(np.max(np.abs(attitude_rate)))
    if largest > room:
        attitude_rate = attitude_rate * (room / largest)
    low, high = -np.inf, np.inf  # the depth rate that keeps every piston within its speed
    for sign, rate in zip(depth_column.tolist(), attitude_rate.tolist(), strict=True):
        a, b = (-down - rate) / sign, (up - rate) / sign
        low, high = max(low, min(a, b)), min(high, max(a, b))
    depth_rate = min(max(depth_rate, low), high)  # 0 is always within: room <= slowest
    step = (depth_rate * depth_column + attitude_rate) * dt_s
    if dt_s > 0.0:  # never past the wanted strokes
        step = np.where(np.abs(step) > np.abs(move), move, step)
    command: FloatArray = np.clip(base + step, lower_mm, upper_mm)
    return command
