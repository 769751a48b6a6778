"""`reefglider-campaign` (also `python -m sitl.campaign`): run a scenario N times, or report on
the results. docs/campaigns.md has the whole story; `--help` the options."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from sitl.campaign.execute import Executor, Row, execute, jobs
from sitl.campaign.report import (
    ResultsError,
    compare_rows,
    draw_figures,
    read_rows,
    summary_lines,
    table_lines,
)
from sitl.campaign.scenario import ScenarioError, load_scenario
from sitl.cli_args import param_override

EPILOG = """examples:
  reefglider-campaign campaigns/depth_hold.toml -n 200 -o depth_hold.jsonl
  reefglider-campaign campaigns/depth_hold.toml -n 200 -o depth_hold.jsonl --dask-local
  reefglider-campaign campaigns/paper_depth_steps.toml -n 1000 -o steps.jsonl --scheduler tcp://cluster:8786
  reefglider-campaign campaigns/control_step_0_17_0_58.toml -n 200 -o step-0.jsonl \
      --param CTRL_TYPE=0                              # one controller, whatever the default
  reefglider-campaign report depth_hold.jsonl          # the table, and depth_hold-*.png
  reefglider-campaign table step-0.jsonl step-1.jsonl step-2.jsonl   # p50/p95 side by side
  reefglider-campaign compare pool.jsonl dask.jsonl    # the same rows, run by run?
"""


def _count(text: str) -> int:
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: the number of runs is a whole number >= 1")
    return int(text)


def _workers(text: str) -> int:
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: workers is a whole number >= 1")
    return int(text)


def run_parser() -> argparse.ArgumentParser:
    """The command line of a campaign run."""
    parser = argparse.ArgumentParser(
        prog="reefglider-campaign", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Fly a scenario N times in process over perturbed plants, seeded from "
                    "numpy.random.SeedSequence(seed).spawn(N); one JSON row per run, then a "
                    "summary. 'reefglider-campaign report RESULTS' reports on a results file.")
    parser.add_argument("scenario", type=Path, help="the scenario file (TOML)")
    parser.add_argument("-n", "--runs", type=_count, required=True, metavar="N",
                        help="how many runs")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="RESULTS.jsonl",
                        help="the results file (JSON Lines, one row per run; replaced)")
    parser.add_argument("--param", type=param_override, action="append", default=[],
                        metavar="NAME=VALUE",
                        help="set this parameter in every run, over the scenario's [params] "
                             "(repeatable; checked as the scenario's are), e.g. CTRL_TYPE=0")
    parser.add_argument("--bounds-from", type=Path, metavar="RESULTS.jsonl",
                        help="take each run's move_bound_s from this earlier campaign's row of "
                             "the same run when its plant and its bound's move are the same "
                             "(another controller on the same scenario and seed): the bound "
                             "costs seconds of CPU a run")
    parser.add_argument("--workers", type=_workers, metavar="K",
                        help="local worker processes (default: one per core)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="run on this Dask distributed scheduler's cluster")
    where.add_argument("--dask-local", action="store_true",
                       help="run on a Dask LocalCluster started here")
    return parser


def report_parser() -> argparse.ArgumentParser:
    """The command line of `reefglider-campaign report`."""
    parser = argparse.ArgumentParser(
        prog="reefglider-campaign report",
        description="Print a results file's summary and draw its histograms and a "
                    "metric-against-perturbation scatter to PNG.")
    parser.add_argument("results", type=Path, help="a results file (JSON Lines)")
    parser.add_argument("--figures", type=Path, metavar="PREFIX",
                        help="write PREFIX-histograms.png and PREFIX-scatter.png (default: "
                             "next to the results, named after them)")
    parser.add_argument("--metric", default="rms_depth_error_m",
                        help="the metric of the scatter (default rms_depth_error_m)")
    return parser


def _progress(total: int) -> Any:
    """A progress bar on a terminal (tqdm), else None."""
    if not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="run", file=sys.stderr)


def run_campaign(argv: Sequence[str]) -> int:
    parser = run_parser()
    args = parser.parse_args(list(argv))
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"reefglider-campaign: error: {exc}", file=sys.stderr)
        return 2
    if args.param:
        scenario = dataclasses.replace(scenario, params={**scenario.params, **dict(args.param)})
    if not args.output.parent.resolve().is_dir():
        parser.error(f"{args.output}: its directory {args.output.parent} does not exist")
    executor = Executor(workers=args.workers, scheduler=args.scheduler,
                        dask_local=args.dask_local)
    earlier = None
    if args.bounds_from is not None:
        earlier_rows = _rows_of(args.bounds_from)
        if earlier_rows is None:
            return 2
        earlier = {int(row["run"]): row for row in earlier_rows}
    runs = jobs(scenario, args.runs, earlier)
    print(f"campaign {scenario.title!r}: {args.runs} runs of {args.scenario} "
          f"({scenario.duration_s:g} s each) on a {executor.describe()}, seed {scenario.seed}, "
          f"rows to {args.output}", flush=True)
    if scenario.params:
        print("parameters: " + ", ".join(f"{name}={value:g}"
                                         for name, value in scenario.params.items()), flush=True)
    rows: list[Row] = []
    bar = _progress(args.runs)
    started = time.perf_counter()
    try:
        with args.output.open("w", encoding="utf-8") as out:
            def on_row(row: Row) -> None:
                _write(out, row)
                rows.append(row)
                if bar is not None:
                    bar.update(1)

            execute(runs, executor, on_row)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"reefglider-campaign: interrupted: {len(rows)} of {args.runs} rows kept in "
              f"{args.output}", file=sys.stderr)
        return 130
    except ImportError as exc:
        print(f"reefglider-campaign: error: {exc}", file=sys.stderr)
        return 2
    wall_s = time.perf_counter() - started
    if bar is not None:
        bar.close()
    for line in summary_lines(sorted(rows, key=lambda row: int(row["run"])), args.runs):
        print(line)
    print(f"wall time {wall_s:.1f} s, {len(rows) / wall_s:.2f} runs/s on a "
          f"{executor.describe()}")
    return 0 if all(row["status"] == "ok" for row in rows) else 1


def _write(out: IO[str], row: Row) -> None:
    out.write(json.dumps(row, allow_nan=False) + "\n")
    out.flush()


def _rows_of(path: Path) -> list[Row] | None:
    """A results file's rows, its damaged lines named on stderr; None (the error said) when it
    cannot be read or holds no rows."""
    try:
        rows, notes = read_rows(path)
    except ResultsError as exc:
        print(f"reefglider-campaign: error: {exc}", file=sys.stderr)
        return None
    for note in notes:
        print(note, file=sys.stderr)
    if not rows:
        print(f"reefglider-campaign: error: {path} holds no rows", file=sys.stderr)
        return None
    return rows


def report(argv: Sequence[str]) -> int:
    args = report_parser().parse_args(list(argv))
    rows = _rows_of(args.results)
    if rows is None:
        return 2
    for line in summary_lines(rows):
        print(line)
    prefix = args.figures or args.results.with_suffix("")
    try:
        written = draw_figures(rows, prefix, args.metric)
    except ImportError:
        print("reefglider-campaign: no figures: matplotlib is not installed (the plot extra)",
              file=sys.stderr)
        return 1
    for path in written:
        print(f"figure: {path}")
    return 0


def compare_parser() -> argparse.ArgumentParser:
    """The command line of `reefglider-campaign compare`."""
    parser = argparse.ArgumentParser(
        prog="reefglider-campaign compare",
        description="Whether two results files hold the same row for every run (matched by "
                    "run number, whatever order they finished in): the same scenario and N on "
                    "two executors, or on two machines, must give the same rows.")
    parser.add_argument("first", type=Path, help="a results file (JSON Lines)")
    parser.add_argument("second", type=Path, help="another results file")
    return parser


def compare(argv: Sequence[str]) -> int:
    args = compare_parser().parse_args(list(argv))
    try:
        (first, first_notes), (second, second_notes) = (read_rows(args.first),
                                                        read_rows(args.second))
    except ResultsError as exc:
        print(f"reefglider-campaign: error: {exc}", file=sys.stderr)
        return 2
    for note in first_notes + second_notes:
        print(note, file=sys.stderr)
    differences = compare_rows(first, second)
    for line in differences:
        print(line)
    if differences:
        print(f"{len(differences)} of {len({row['run'] for row in first + second})} runs differ")
        return 1
    print(f"{len(first)} rows, the same in both files")
    return 0


def table_parser() -> argparse.ArgumentParser:
    """The command line of `reefglider-campaign table`."""
    parser = argparse.ArgumentParser(
        prog="reefglider-campaign table",
        description="docs/control.md's controller table over the runs of each results file, "
                    "as one markdown table: a row per figure (the move_* and hold_* metrics), "
                    "p50 and p95 per file (one file per controller: the same scenario with "
                    "--param CTRL_TYPE=0, 1, 2), and the runs finished, failed and unsettled.")
    parser.add_argument("results", type=Path, nargs="+", help="results files (JSON Lines)")
    return parser


def table(argv: Sequence[str]) -> int:
    args = table_parser().parse_args(list(argv))
    results = []
    for path in args.results:
        rows = _rows_of(path)
        if rows is None:
            return 2
        results.append((path, rows))
    for line in table_lines(results):
        print(line)
    return 0 if all(row.get("status") == "ok" for _, rows in results for row in rows) else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run a campaign, `report RESULTS`, `compare A B` or `table A B ...`; the exit status (0
    all runs finished or the rows the same, 1 some failed or differ, 2 bad input, 130
    interrupted)."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    if arguments and arguments[0] == "report":
        return report(arguments[1:])
    if arguments and arguments[0] == "table":
        return table(arguments[1:])
    if arguments and arguments[0] == "compare":
        return compare(arguments[1:])
    return run_campaign(arguments)


if __name__ == "__main__":
    sys.exit(main())
