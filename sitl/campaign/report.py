"""A campaign's results: the summary (percentiles per metric, the worst runs with the command
that replays each alone, the failed runs), the figures (`reefglider-campaign report`) and the
controller table of several results files side by side (`reefglider-campaign table`).

A results file is JSON Lines, one row per run in the order the runs finished (the `run` field
is the run's number); `read_rows` reads it, a damaged line is reported and skipped.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Row = dict[str, Any]
FloatArray = NDArray[np.float64]

METRICS: tuple[tuple[str, str], ...] = (
    ("settling_time_s", "s"),
    ("overshoot_m", "m"),
    ("rms_depth_error_m", "m"),
    ("max_roll_error_deg", "deg"),
    ("max_pitch_error_deg", "deg"),
    ("piston_travel_mm", "mm"),
    ("piston_moving_fraction", ""),
    ("energy_j", "J"),
    ("mission_time_s", "s"),
    ("failsafe_events", ""),
    ("move_settling_s", "s"),
    ("move_bound_s", "s"),
    ("move_settling_ratio", ""),
    ("move_overshoot_m", "m"),
    ("move_max_tilt_deg", "deg"),
    ("move_submerged_tilt_deg", "deg"),
    ("hold_rms_m", "m"),
    ("hold_moving_fraction", ""),
    ("hold_travel_mm_per_min", "mm/min"),
)
WORST_OF = ("settling_time_s", "rms_depth_error_m", "overshoot_m", "max_roll_error_deg",
            "max_pitch_error_deg", "move_settling_ratio")
"""The metrics whose worst runs the summary names (larger is worse; an unsettled step is the
worst settling of all)."""
PERCENTILES = (5, 50, 95)
WORST_COUNT = 3
TABLE_ROWS: tuple[tuple[str, str, float, str], ...] = (
    ("move_settling_s", "settling", 1.0, "{:.1f} s"),
    ("move_bound_s", "the physical bound of the same move", 1.0, "{:.1f} s"),
    ("move_settling_ratio", "settling / bound", 1.0, "{:.2f} x"),
    ("move_overshoot_m", "overshoot", 100.0, "{:.1f} cm"),
    ("move_max_tilt_deg", "largest roll/pitch while moving", 1.0, "{:.2f} deg"),
    ("move_submerged_tilt_deg", "largest roll/pitch while moving, submerged", 1.0,
     "{:.2f} deg"),
    ("hold_rms_m", "depth RMS, hold", 1000.0, "{:.1f} mm"),
    ("hold_moving_fraction", "pistons moving, hold", 100.0, "{:.0f} %"),
    ("hold_travel_mm_per_min", "piston travel, hold", 1.0, "{:.0f} mm/min"),
)
"""docs/control.md's table: (metric, row label, scale, format) in its order."""
TABLE_PERCENTILES = (50, 95)


class ResultsError(ValueError):
    """A results file that cannot be read at all."""


def read_rows(path: Path) -> tuple[list[Row], list[str]]:
    """The rows of a results file, by run number, and a note per line that was not a row.

    Raises:
        ResultsError: the file cannot be read.
    """
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    rows: list[Row] = []
    notes: list[str] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            notes.append(f"{path}:{number}: skipped, not a JSON row ({exc.msg})")
            continue
        if not isinstance(row, dict) or not isinstance(row.get("run"), int):
            notes.append(f"{path}:{number}: skipped, not a run's row")
            continue
        rows.append(row)
    return sorted(rows, key=lambda row: int(row["run"])), notes


def compare_rows(first: Sequence[Row], second: Sequence[Row]) -> list[str]:
    """How two campaigns' rows differ, run by run ([] when every run's row is the same).

    Rows are matched by their `run` number, so the order the runs finished in does not matter
    (a process pool and a Dask cluster finish them in different orders).
    """
    by_run = [{int(row["run"]): row for row in rows} for rows in (first, second)]
    differences = []
    for run in sorted(by_run[0].keys() | by_run[1].keys()):
        a, b = by_run[0].get(run), by_run[1].get(run)
        if a is None or b is None:
            differences.append(f"run {run}: only in the {'second' if a is None else 'first'}")
            continue
        keys = [key for key in sorted(a.keys() | b.keys()) if a.get(key) != b.get(key)]
        if keys:
            differences.append(f"run {run}: differs in {', '.join(keys)}")
    return differences


def metric_values(rows: Iterable[Row], name: str) -> list[float]:
    """The finite values of one metric over the runs that finished."""
    values = []
    for row in rows:
        value = (row.get("metrics") or {}).get(name)
        if isinstance(value, int | float) and not isinstance(value, bool) \
                and math.isfinite(value):
            values.append(float(value))
    return values


@dataclass(frozen=True, slots=True)
class MetricSummary:
    """One metric over the campaign.

    Attributes:
        name: the metric.
        unit: its unit.
        count: runs with a value.
        missing: runs that finished without one (an unsettled step, no mission).
        percentiles: (percentile, value) pairs.
        mean, minimum, maximum: over the runs with a value.
    """

    name: str
    unit: str
    count: int
    missing: int
    percentiles: tuple[tuple[int, float], ...]
    mean: float
    minimum: float
    maximum: float


def summarise_metric(rows: Sequence[Row], name: str, unit: str) -> MetricSummary | None:
    """None when no run has the metric at all."""
    finished = [row for row in rows if row.get("status") == "ok"]
    values = metric_values(finished, name)
    missing = len(finished) - len(values)
    if not values:
        return None
    array = np.asarray(values)
    return MetricSummary(
        name=name, unit=unit, count=len(values), missing=missing,
        percentiles=tuple((p, float(np.percentile(array, p))) for p in PERCENTILES),
        mean=float(np.mean(array)), minimum=float(np.min(array)), maximum=float(np.max(array)))


def worst_runs(rows: Sequence[Row], name: str, count: int = WORST_COUNT) -> list[Row]:
    """The runs with the largest value of a metric (for settling time, unsettled runs first)."""
    finished = [row for row in rows if row.get("status") == "ok"]

    def badness(row: Row) -> float:
        metrics = row.get("metrics") or {}
        value = metrics.get(name)
        if value is None and _never_settled(metrics, name):
            return math.inf
        return float(value) if isinstance(value, int | float) else -math.inf

    ranked = sorted(finished, key=lambda row: (-badness(row), int(row["run"])))
    return [row for row in ranked if badness(row) > -math.inf][:count]


def summary_lines(rows: Sequence[Row], total: int | None = None) -> list[str]:
    """The summary as text: counts, a table of percentiles, the worst and the failed runs."""
    finished = [row for row in rows if row.get("status") == "ok"]
    failed = [row for row in rows if row.get("status") != "ok"]
    expected = f" of {total}" if total is not None else ""
    lines = [f"runs: {len(rows)}{expected} recorded, {len(finished)} finished, "
             f"{len(failed)} failed"]
    completion = [row["metrics"].get("mission_complete") for row in finished
                  if row.get("metrics", {}).get("mission_complete") is not None]
    if completion:
        lines.append(f"missions completed: {sum(bool(c) for c in completion)} of "
                     f"{len(completion)}")
    failsafes = Counter(name for row in finished for name in row["metrics"].get("failsafes", []))
    if failsafes:
        lines.append("failsafes (runs): " + ", ".join(f"{name} {n}"
                                                     for name, n in failsafes.most_common()))
    header = f"{'metric':<34}{'n':>5}{'none':>6}" + "".join(f"{'p' + str(p):>11}"
                                                          for p in PERCENTILES)
    header += f"{'mean':>11}{'min':>11}{'max':>11}"
    table = [header]
    for name, unit in METRICS:
        summary = summarise_metric(rows, name, unit)
        if summary is None:
            continue
        label = f"{name} ({unit})" if unit else name
        cells = "".join(f"{value:>11.4g}" for _, value in summary.percentiles)
        table.append(f"{label:<34}{summary.count:>5}{summary.missing:>6}{cells}"
                     f"{summary.mean:>11.4g}{summary.minimum:>11.4g}{summary.maximum:>11.4g}")
    if len(table) > 1:
        lines += table
    for name in WORST_OF:
        worst = worst_runs(rows, name)
        if not worst:
            continue
        lines.append(f"worst {name}:")
        for row in worst:
            value = row["metrics"].get(name)
            shown = "unsettled" if value is None else f"{value:.4g}"
            lines.append(f"  run {row['run']}: {shown}: {row.get('replay', '')}")
    for row in failed:
        error = str(row.get("error", "")).strip().splitlines()
        lines.append(f"failed run {row['run']}: {error[-1] if error else 'no error recorded'}")
        if row.get("replay"):
            lines.append(f"  replay: {row['replay']}")
    return lines


def _never_settled(metrics: dict[str, Any], name: str) -> bool:
    """Whether a settling metric's None is a step (settling_time_s: any step; the move_*
    ones: the move) that never settled, rather than no step at all."""
    if name == "settling_time_s":
        return bool(metrics.get("unsettled_steps"))
    if name in ("move_settling_s", "move_settling_ratio"):
        return (metrics.get("move_overshoot_m") is not None
                and metrics.get("move_settling_s") is None)
    return False


def _table_values(rows: Sequence[Row], name: str) -> FloatArray:
    """One table metric over the finished runs; an unsettled move counts as +inf settling."""
    values = []
    for row in rows:
        if row.get("status") != "ok":
            continue
        metrics = row.get("metrics") or {}
        value = metrics.get(name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            values.append(float(value))
        elif _never_settled(metrics, name):
            values.append(math.inf)
    return np.asarray(values, dtype=np.float64)


def _percentile(values: FloatArray, p: int) -> float:
    """numpy's linear percentile, +inf where it reaches into the unsettled runs."""
    value = float(np.percentile(values, p))
    return math.inf if math.isnan(value) else value


def _label(path: Path, rows: Sequence[Row]) -> str:
    """A results file's column name: its stem, and the parameters its runs flew with."""
    params = {json.dumps(row.get("params") or {}, sort_keys=True) for row in rows}
    if len(params) != 1:
        return path.stem
    given = json.loads(params.pop())
    shown = ", ".join(f"{name}={value:g}" for name, value in given.items())
    return f"{path.stem} ({shown})" if shown else path.stem


def table_lines(results: Sequence[tuple[Path, Sequence[Row]]]) -> list[str]:
    """docs/control.md's table over the runs of each results file, as markdown: a row per
    figure, p50 and p95 per file (one file per controller), then the runs finished, failed and
    unsettled. Percentiles are over the finished runs, an unsettled move counting as the
    slowest (shown "unsettled" where a percentile reaches it)."""
    header = ["figure"] + [f"{_label(path, rows)}: p{p}" for path, rows in results
                           for p in TABLE_PERCENTILES]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for name, label, scale, form in TABLE_ROWS:
        cells = []
        for _, rows in results:
            values = _table_values(rows, name)
            for p in TABLE_PERCENTILES:
                if not len(values):
                    cells.append("-")
                    continue
                value = _percentile(values, p)
                cells.append("unsettled" if math.isinf(value) else form.format(scale * value))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    counts = []
    for _, rows in results:
        finished = [row for row in rows if row.get("status") == "ok"]
        unsettled = sum(1 for row in finished
                        if _never_settled(row.get("metrics") or {}, "move_settling_s"))
        counts.append(f"{len(finished)} finished, {len(rows) - len(finished)} failed, "
                      f"{unsettled} unsettled")
        counts.append("")
    lines.append("| runs | " + " | ".join(counts) + " |")
    return lines


def _panels(plt: Any, count: int, columns: int) -> tuple[Any, list[Any]]:
    """A figure of `count` panels in rows of `columns`: the figure and the panels in use (the
    rest of the grid hidden)."""
    grid = math.ceil(count / columns)
    figure, axes = plt.subplots(grid, columns, figsize=(4 * columns, 3.2 * grid),
                                squeeze=False)
    panels = list(axes.flat)
    for axis in panels[count:]:
        axis.set_visible(False)
    return figure, panels[:count]


def _save(plt: Any, figure: Any, title: str, path: Path) -> Path:
    """Title, lay out, write and close a figure; returns where it went."""
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def draw_figures(rows: Sequence[Row], prefix: Path, metric: str) -> list[Path]:
    """Histograms of every metric, and `metric` against each perturbation, as PNG files named
    from prefix (PREFIX-histograms.png, PREFIX-scatter.png); returns the files written.

    Raises:
        ImportError: matplotlib is not installed (the plot extra).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []
    shown = [(name, unit) for name, unit in METRICS if metric_values(rows, name)]
    if shown:
        figure, axes = _panels(plt, len(shown), 3)
        for axis, (name, unit) in zip(axes, shown, strict=False):
            axis.hist(metric_values(rows, name), bins=30, color="tab:blue")
            axis.set_xlabel(f"{name} ({unit})" if unit else name)
            axis.set_ylabel("runs")
        written.append(_save(plt, figure, f"{len(rows)} runs",
                             prefix.with_name(prefix.name + "-histograms.png")))
    keys = sorted({key for row in rows for key in (row.get("perturbation") or {})})
    pairs = [(row["perturbation"], (row.get("metrics") or {}).get(metric)) for row in rows
             if row.get("status") == "ok" and row.get("perturbation")]
    pairs = [(p, v) for p, v in pairs if isinstance(v, int | float) and math.isfinite(v)]
    if keys and pairs:
        figure, axes = _panels(plt, len(keys), min(3, len(keys)))
        for axis, key in zip(axes, keys, strict=False):
            axis.scatter([p.get(key, 0.0) for p, _ in pairs], [v for _, v in pairs], s=8)
            axis.set_xlabel(key)
            axis.set_ylabel(metric)
        written.append(_save(plt, figure, f"{metric} against each perturbation",
                             prefix.with_name(prefix.name + "-scatter.png")))
    return written
