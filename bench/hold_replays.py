"""Replay chosen runs of a campaign's results and print the hold's figures over them.

    PYTHONPATH=. .venv/bin/python -m bench.hold_replays RESULTS.jsonl --scenario TOML
        [--runs 7,10,14] [--flagged] [--every 5] [--workers 2] [-o ROWS.jsonl]

Each chosen row's `replay` command (the exact `reefglider-sitl --in-process ...` that reproduces
it, docs/campaigns.md) is flown again in process with this tree's code, and its figures are
computed as the campaign computes them (sitl.campaign.metrics, the scenario's bands; the bound
is the row's own `move_bound_s`, the plant being the same). `--flagged` takes the runs whose
recorded hold RMS is above 18 mm or that ended outside the band; `--every N` adds every Nth run.
Printed, for the recorded rows and for the replays side by side: the runs ending outside the
band, and p50 and p95 of the hold's RMS, pistons moving, travel and settling / bound, with the
wall time and the load average. `-o` writes the replayed rows (run, metrics) as JSON lines.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from sitl.__main__ import build_parser, config_from_args
from sitl.campaign.metrics import Bands, TraceRecorder, compute_metrics
from sitl.campaign.scenario import load_scenario
from sitl.inprocess import InProcessRun

FLAG_RMS_M = 0.018
"""A recorded hold RMS above this flags a run (m)."""

FIGURES = (
    ("hold RMS (mm)", "hold_rms_m", 1000.0),
    ("pistons moving, hold (%)", "hold_moving_fraction", 100.0),
    ("travel, hold (mm/min)", "hold_travel_mm_per_min", 1.0),
    ("settling (s)", "move_settling_s", 1.0),
    ("settling / bound", "move_settling_ratio", 1.0),
)


def replay(job: tuple[str, float | None, Bands]) -> dict[str, Any]:
    """Fly one row's replay command in process; its metrics."""
    command, bound_s, bands = job
    argv = shlex.split(command)[1:]
    with tempfile.TemporaryDirectory(prefix="hold-replay-") as empty:
        config = config_from_args(build_parser().parse_args([*argv, "--data-dir", empty]))
        recorder = TraceRecorder()
        InProcessRun(config, lambda line: None, tick_log=False, observer=recorder).run()
    return compute_metrics(recorder.trace(), bands, bound_s)


def flagged(metrics: dict[str, Any]) -> bool:
    """The recorded run drifted (hold RMS above FLAG_RMS_M) or ended outside the band."""
    return bool((metrics["hold_rms_m"] or 0.0) > FLAG_RMS_M or metrics["unsettled_steps"])


def summary(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Outside the band at the end, and p50 / p95 of each figure (an unsettled move counts as
    the slowest)."""
    lines = [f"outside the band at the end: {sum(bool(m['unsettled_steps']) for m in rows)}"
             f" of {len(rows)}"]
    for label, key, scale in FIGURES:
        values = np.array([math.inf if m[key] is None else m[key] * scale for m in rows])
        p50, p95 = np.percentile(values, [50, 95], method="inverted_cdf")
        lines.append(f"{label}: p50 {p50:.2f}, p95 {p95:.2f}")
    above = sum((m["hold_moving_fraction"] or 0.0) > 0.05 for m in rows)
    lines.append(f"runs with pistons moving in more than 5 % of the hold: {above}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Choose, replay, print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="a campaign's JSON lines")
    parser.add_argument("--scenario", type=Path, required=True,
                        help="its campaign file (for the metrics' bands)")
    parser.add_argument("--runs", default="", help="run numbers, comma-separated")
    parser.add_argument("--flagged", action="store_true",
                        help="the runs that drifted or ended outside the band")
    parser.add_argument("--every", type=int, default=0, help="also every Nth run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("-o", "--output", type=Path, help="write the replayed rows here")
    args = parser.parse_args(argv)
    bands = load_scenario(args.scenario).bands
    rows = [json.loads(line) for line in args.results.read_text().splitlines() if line]
    ok = [row for row in rows if row.get("status") == "ok"]
    wanted = {int(text) for text in args.runs.split(",") if text.strip()}
    chosen = [row for row in ok
              if row["run"] in wanted or (args.flagged and flagged(row["metrics"]))
              or (args.every > 0 and row["run"] % args.every == 0)]
    jobs = [(row["replay"], row["metrics"]["move_bound_s"], bands) for row in chosen]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        replayed = list(pool.map(replay, jobs))
    wall_s = time.perf_counter() - start
    if args.output is not None:
        with args.output.open("w", encoding="utf-8") as out:
            for row, metrics in zip(chosen, replayed, strict=True):
                out.write(json.dumps({"run": row["run"], "metrics": metrics}) + "\n")
    print(f"{len(chosen)} runs of {args.results}, {wall_s:.0f} s wall with {args.workers} "
          f"workers, load average {load:.1f} at the start and {os.getloadavg()[0]:.1f} at the end")
    recorded = summary([row["metrics"] for row in chosen])
    now = summary(replayed)
    width = max(len(line) for line in recorded)
    print(f"{'recorded':<{width}} | replayed now")
    for before, after in zip(recorded, now, strict=True):
        print(f"{before:<{width}} | {after}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
