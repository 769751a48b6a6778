"""`reefglider-bound`: the minimum time of a rest-to-rest depth change on the plant (sitl.bound).

A SITL-side command, not a `reefglider-trim` subcommand: the bound is a property of the plant
(its added mass and drag come from sitl.hydrodynamics), and autopilot/ may not import sitl/.

Depths are the autopilot's: metres below where the vehicle floats at rest with every piston at
--surface-stroke (the SITL boots there and the depth sensor is zeroed there); --from 0 starts
floating at that stroke, any other start is submerged at rest at the neutral stroke.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

from autopilot.errors import VehicleFileError
from autopilot.model.vehicle import load_vehicle
from sitl.bound import Bound, HeaveModel, PlantCheck, check_on_plant, minimum_time, settle_bound_s
from sitl.cli_args import number as _number
from sitl.environment import parse_water_density
from sitl.plant import Perturbation, Plant, PlantConfig

EPILOG = """examples:
  reefglider-bound --from 0.17 --to 0.58                  the paper's step, nominal plant
  reefglider-bound --from 0 --to 0.5 --mass-pct 5 --drag-pct -5 --added-mass-pct 5
"""


def _depth(text: str) -> float:
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: a depth is >= 0 (0 is floating)")
    return value


def _percent(text: str) -> float:
    value = _number(text)
    if value <= -100.0:
        raise argparse.ArgumentTypeError(f"{text!r}: a perturbation must be above -100 %")
    return value


def _water(text: str) -> float:
    try:
        return parse_water_density(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(
        prog="reefglider-bound", description=__doc__.splitlines()[0],
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--from", dest="start", type=_depth, required=True, metavar="M",
                        help="starting depth below the floating zero (m); 0: floating")
    parser.add_argument("--to", dest="goal", type=_depth, required=True, metavar="M",
                        help="goal depth below the floating zero (m), fully submerged")
    parser.add_argument("--vehicle", type=Path, metavar="FILE",
                        help="vehicle TOML (default: the packaged reefglider.toml)")
    parser.add_argument("--water", type=_water, default=997.0, metavar="fresh|salt|KG_M3",
                        help="water density (default fresh, 997)")
    for name, what in (("mass", "mass"), ("volume", "displaced volume"), ("drag", "drag"),
                       ("added-mass", "added mass")):
        parser.add_argument(f"--{name}-pct", type=_percent, default=0.0, metavar="PCT",
                            help=f"plant's {what} against the model, percent (default 0)")
    parser.add_argument("--surface-stroke", type=_number, default=100.0, metavar="MM",
                        help="stroke of every piston floating at the zero (default 100)")
    parser.add_argument("--every", type=_number, default=0.5, metavar="S",
                        help="print the trajectory every S seconds (default 0.5)")
    parser.add_argument("--csv", type=Path, metavar="FILE",
                        help="write the whole optimal trajectory (t, depth, w, stroke) here")
    parser.add_argument("--no-check", action="store_true",
                        help="skip flying the switching sequence on the 6-DOF plant")
    return parser


def report(bound: Bound, zero_m: float, every_s: float, check: PlantCheck | None) -> str:
    """The bound, its plan, the trajectory and the plant check, as text."""
    t1, t2 = bound.switch_s
    first, second, last = bound.arcs
    lines = [
        f"minimum time {bound.start_depth_m - zero_m:.3f} m -> "
        f"{bound.goal_depth_m - zero_m:.3f} m, rest to rest: {bound.time_s:.2f} s "
        f"(within 3 cm after {settle_bound_s(bound):.2f} s)",
        f"  neutral stroke {bound.neutral_mm:.1f} mm, start {bound.start_mm:.1f} mm",
        f"  pistons: to {first.target_mm:.0f} mm from 0 s, to {second.target_mm:.0f} mm from "
        f"{t1:.2f} s, to {last.target_mm:.1f} mm from {t2:.2f} s, arriving at "
        f"{bound.time_s:.2f} s",
        f"  heave model at T: depth error {1000 * bound.residual[0]:.3f} mm, speed "
        f"{1000 * bound.residual[1]:.3f} mm/s; cheaper grid points reaching the goal: "
        f"{bound.grid_cheaper}",
        "",
        "     t_s   depth_m    w_m_s  stroke_mm",
    ]
    rows = bound.trajectory.rows
    next_s = 0.0
    for index, (t, z, w, s) in enumerate(rows):
        if t + 1e-9 >= next_s or index == len(rows) - 1:
            lines.append(f"  {t:6.2f}  {z - zero_m:8.4f}  {w:7.4f}  {s:9.2f}")
            next_s += every_s
    if check is not None:
        lines += [
            "",
            "the same sequence on the 6-DOF plant (20 ms ticks): depth error at T "
            f"{1000 * check.depth_error_m:+.1f} mm, speed {1000 * check.speed_m_s:+.1f} mm/s, "
            f"within 3 cm after {check.settle_3cm_s:.2f} s, overshoot "
            f"{100 * check.overshoot_m:.1f} cm, largest tilt {check.max_tilt_deg:.2f} deg",
        ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; 0 on success, 2 on a bad vehicle file or an impossible move."""
    args = build_parser().parse_args(argv)
    try:
        model = load_vehicle(args.vehicle)
    except VehicleFileError as exc:
        print(f"reefglider-bound: {exc}", file=sys.stderr)
        return 2
    perturbation = Perturbation(mass_pct=args.mass_pct, volume_pct=args.volume_pct,
                                drag_pct=args.drag_pct, added_mass_pct=args.added_mass_pct)
    plant = Plant(model, PlantConfig(water_density_kg_m3=args.water, floor_depth_m=None,
                                     perturbation=perturbation))
    zero_m = plant.initial_state(None, (args.surface_stroke,) * 4).depth_m
    heave = HeaveModel.from_plant(plant)
    start_mm = args.surface_stroke if args.start == 0.0 else None
    try:
        bound = minimum_time(heave, zero_m + args.start, zero_m + args.goal, start_mm)
    except ValueError as exc:
        print(f"reefglider-bound: {exc}", file=sys.stderr)
        return 2
    check = None if args.no_check else check_on_plant(plant, bound)
    print(report(bound, zero_m, args.every, check))
    if args.csv is not None:
        with args.csv.open("w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(("t_s", "depth_m", "w_m_s", "stroke_mm"))
            for t, z, w, s in bound.trajectory.rows:
                writer.writerow((f"{t:.3f}", f"{z - zero_m:.5f}", f"{w:.5f}", f"{s:.3f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
