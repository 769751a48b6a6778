"""A campaign's scenario file (TOML): what every run flies, for how long, and the distributions
of the plant's perturbations (docs/campaigns.md has the format and the shipped examples).

    title = "Depth hold at 0.5 m over perturbed plants"
    seed = 20261217            # the root of numpy.random.SeedSequence(seed).spawn(N)
    duration_s = 120           # vehicle time of each run
    timeout_s = 600            # wall-clock limit of each run (a slower one is recorded failed)
    mode = "ALT_HOLD"          # or: mission = "../missions/depth_hold.toml"
    target_depth_m = 0.5
    depth_targets_at = [[45.0, 0.58]]  # later depth targets: [vehicle time s, depth m], ...

    [params]                   # set over PARAM_SET before anything else, checked at load
    CTRL_TYPE = 2

    [perturb]                  # the keys of reefglider-sitl --perturb (sitl.perturb)
    mass = { normal = [0.0, 2.0] }
    cob_x_mm = { uniform = [-3.0, 3.0] }
    drag = 10                  # a constant

    [metrics]
    depth_band_m = 0.05
    angle_band_deg = 2.0

A file that cannot be used is refused before anything runs, with one `ScenarioError` naming the
file and the line.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.core.state import Mode
from gcs_scripts.formats import read_mission
from gcs_scripts.mission_files import Item, MissionFileError
from sitl import perturb
from sitl.campaign.metrics import Bands
from sitl.inprocess import check_param

DISTRIBUTIONS: dict[str, tuple[int | None, str]] = {
    "normal": (2, "[mean, sd]"),
    "uniform": (2, "[low, high]"),
    "triangular": (3, "[low, mode, high]"),
    "choice": (None, "[value, value, ...]"),
}
TOP_KEYS = ("title", "seed", "duration_s", "timeout_s", "mission", "mode", "target_depth_m",
            "depth_targets_at", "target_attitude_deg", "start_depth_m", "vehicle_file",
            "params", "perturb", "metrics")
METRIC_KEYS = ("depth_band_m", "angle_band_deg", "hold_tail_s", "bound")
DEFAULT_TIMEOUT_S = 3600.0


class ScenarioError(ValueError):
    """A scenario file that cannot be used: `file:line: what is wrong`."""


@dataclass(frozen=True, slots=True)
class Distribution:
    """How one perturbation is drawn.

    Attributes:
        kind: "constant", or one of DISTRIBUTIONS.
        parameters: its numbers, in the order DISTRIBUTIONS gives.
    """

    kind: str
    parameters: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        """One value (a constant draws nothing, so adding one does not shift the others)."""
        p = self.parameters
        if self.kind == "constant":
            return p[0]
        if self.kind == "normal":
            return float(rng.normal(p[0], p[1]))
        if self.kind == "uniform":
            return float(rng.uniform(p[0], p[1]))
        if self.kind == "triangular":
            return float(rng.triangular(p[0], p[1], p[2])) if p[0] < p[2] else p[0]
        return float(p[int(rng.integers(len(p)))])

    def describe(self) -> str:
        """As written in the file."""
        if self.kind == "constant":
            return f"{self.parameters[0]:g}"
        return f"{self.kind}({', '.join(f'{v:g}' for v in self.parameters)})"


@dataclass(frozen=True, slots=True)
class Scenario:
    """What every run of a campaign flies.

    Attributes:
        path: the file.
        title: its title.
        seed: the root entropy of the runs' seeds.
        duration_s: vehicle time of each run (s).
        timeout_s: wall-clock limit of each run (s).
        mission: the mission file, or None.
        mission_items: its items, or None.
        mode: the mode to fly, or None (with a mission: AUTO).
        target_depth_m: a depth target, or None.
        depth_targets_at: later depth targets, (vehicle time s, depth m) by time.
        target_attitude_deg: (roll, pitch) targets, or None.
        start_depth_m: the starting depth, or None (floating).
        vehicle_file: the vehicle file, or None (the packaged one).
        params: parameters every run sets first (name -> value, checked), in the file's order.
        perturb: the distributions, in sitl.perturb.KEYS order.
        bands: the metrics' settling bands and windows.
    """

    path: Path
    title: str
    seed: int
    duration_s: float
    timeout_s: float
    mission: Path | None = None
    mission_items: tuple[Item, ...] | None = None
    mode: Mode | None = None
    target_depth_m: float | None = None
    depth_targets_at: tuple[tuple[float, float], ...] = ()
    target_attitude_deg: tuple[float, float] | None = None
    start_depth_m: float | None = None
    vehicle_file: Path | None = None
    params: dict[str, float] = field(default_factory=dict)
    perturb: dict[str, Distribution] = field(default_factory=dict)
    bands: Bands = Bands()


class _Lines:
    """Where each key of the file is (TOML parsers do not say)."""

    _TABLE = re.compile(r"^\s*\[([^\[\]]+)\]\s*(#.*)?$")
    _KEY = re.compile(r'^\s*("?)([A-Za-z0-9_\-]+)\1\s*=')

    def __init__(self, text: str) -> None:
        self._where: dict[tuple[str, str], int] = {}
        table = ""
        for number, line in enumerate(text.splitlines(), start=1):
            header = self._TABLE.match(line)
            if header:
                table = header.group(1).strip()
                self._where.setdefault((table, ""), number)
                continue
            key = self._KEY.match(line)
            if key:
                self._where.setdefault((table, key.group(2)), number)

    def of(self, key: str, table: str = "") -> int:
        """The line of key in table (the table's header line, or 1, when not found)."""
        return self._where.get((table, key), self._where.get((table, ""), 1))


def load_scenario(path: Path) -> Scenario:
    """Read and check a scenario file.

    Raises:
        ScenarioError: the file cannot be read or used (the message names the file and line).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not TOML: {exc}") from None
    lines = _Lines(text)

    def fail(message: str, key: str = "", table: str = "") -> ScenarioError:
        return ScenarioError(f"{path}:{lines.of(key, table)}: {message}")

    for key in data:
        if key not in TOP_KEYS:
            raise fail(f"unknown key {key!r}; the keys are: {', '.join(TOP_KEYS)}", key)
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise fail(f"seed must be a whole number >= 0, got {seed!r}", "seed")
    if "duration_s" not in data:
        raise fail("duration_s is missing (vehicle seconds of each run)")
    duration = _positive(data["duration_s"], "duration_s", fail)
    timeout = _positive(data.get("timeout_s", DEFAULT_TIMEOUT_S), "timeout_s", fail)
    mission, items = _mission(path, data, fail)
    mode = _mode(data, fail)
    if mission is None and mode is None:
        raise fail("give a mission (mission = FILE) or a mode (mode = \"ALT_HOLD\", ...)")
    target_depth = _optional_number(data, "target_depth_m", fail, minimum=0.0)
    later = _depth_targets_at(data, fail)
    start_depth = _optional_number(data, "start_depth_m", fail, minimum=0.0)
    attitude = data.get("target_attitude_deg")
    if attitude is not None:
        if not (isinstance(attitude, list) and len(attitude) == 2
                and all(_is_number(v) for v in attitude)):
            raise fail("target_attitude_deg is [roll, pitch] in degrees", "target_attitude_deg")
        attitude = (float(attitude[0]), float(attitude[1]))
    vehicle = data.get("vehicle_file")
    if vehicle is not None:
        if not isinstance(vehicle, str):
            raise fail("vehicle_file is a path", "vehicle_file")
        vehicle = (path.parent / vehicle).resolve()
        if not vehicle.is_file():
            raise fail(f"vehicle_file {vehicle} does not exist", "vehicle_file")
    title = data.get("title", path.stem)
    if not isinstance(title, str):
        raise fail("title is text", "title")
    return Scenario(
        path=path, title=title, seed=seed, duration_s=duration, timeout_s=timeout,
        mission=mission, mission_items=items, mode=mode, target_depth_m=target_depth,
        depth_targets_at=later, target_attitude_deg=attitude, start_depth_m=start_depth,
        vehicle_file=vehicle, params=_params(data.get("params", {}), fail),
        perturb=_perturbations(data.get("perturb", {}), fail),
        bands=_bands(data.get("metrics", {}), fail))


def _is_number(value: Any) -> bool:
    return (not isinstance(value, bool) and isinstance(value, int | float)
            and math.isfinite(value))


def _positive(value: Any, key: str, fail: Any, table: str = "") -> float:
    if not _is_number(value) or value <= 0:
        raise fail(f"{key} must be a positive number, got {value!r}", key, table)
    return float(value)


def _optional_number(data: Mapping[str, Any], key: str, fail: Any,
                     minimum: float) -> float | None:
    value = data.get(key)
    if value is None:
        return None
    if not _is_number(value) or value < minimum:
        raise fail(f"{key} must be a number >= {minimum:g}, got {value!r}", key)
    return float(value)


def _mission(path: Path, data: Mapping[str, Any], fail: Any
             ) -> tuple[Path | None, tuple[Item, ...] | None]:
    name = data.get("mission")
    if name is None:
        return None, None
    if not isinstance(name, str):
        raise fail("mission is a path to a mission file", "mission")
    mission = (path.parent / name).resolve()
    if not mission.is_file():
        raise fail(f"mission file {mission} does not exist", "mission")
    try:
        items = tuple(read_mission(mission))
    except MissionFileError as exc:
        raise fail(f"mission {mission} cannot be used: {exc}", "mission") from None
    return mission, items


def _mode(data: Mapping[str, Any], fail: Any) -> Mode | None:
    name = data.get("mode")
    if name is None:
        return None
    if "mission" in data:
        raise fail("give a mission or a mode, not both (a mission flies in AUTO)", "mode")
    names = ", ".join(m.name for m in Mode)
    if not isinstance(name, str) or name.upper() not in Mode.__members__:
        raise fail(f"mode {name!r} is not one of {names}", "mode")
    return Mode[name.upper()]


def _depth_targets_at(data: Mapping[str, Any], fail: Any) -> tuple[tuple[float, float], ...]:
    pairs = data.get("depth_targets_at")
    if pairs is None:
        return ()
    form = "depth_targets_at is a list of [vehicle time s, depth m] pairs, each >= 0"
    if not isinstance(pairs, list) or not all(
            isinstance(pair, list) and len(pair) == 2
            and all(_is_number(v) and v >= 0 for v in pair) for pair in pairs):
        raise fail(f"{form}, got {pairs!r}", "depth_targets_at")
    if "mission" in data:
        raise fail("depth_targets_at is for a mode's depth targets: a mission sets its own",
                   "depth_targets_at")
    return tuple(sorted((float(t), float(d)) for t, d in pairs))


def _params(table: Any, fail: Any) -> dict[str, float]:
    if not isinstance(table, dict):
        raise fail("[params] is a table of NAME = value", "params")
    checked: dict[str, float] = {}
    for name, value in table.items():
        if not _is_number(value):
            raise fail(f"parameter {name}: a number, got {value!r}", name, "params")
        try:
            stored, number = check_param(name, value)
        except ValueError as exc:
            raise fail(f"[params] {exc}", name, "params") from None
        checked[stored] = number
    return checked


def _perturbations(table: Any, fail: Any) -> dict[str, Distribution]:
    if not isinstance(table, dict):
        raise fail("[perturb] is a table of KEY = distribution", "perturb")
    found: dict[str, Distribution] = {}
    for key, spec in table.items():
        if key not in perturb.BY_NAME:
            raise fail(f"unknown perturbation {key!r}; the keys are: {perturb.known_keys()}",
                       key, "perturb")
        found[key] = _distribution(key, spec, fail)
    return {key: found[key] for key in perturb.NAMES if key in found}


def _distribution(key: str, spec: Any, fail: Any) -> Distribution:
    kinds = ", ".join(f"{name} = {form}" for name, (_, form) in DISTRIBUTIONS.items())
    if _is_number(spec):
        return Distribution("constant", (float(spec),))
    if not isinstance(spec, dict) or len(spec) != 1:
        raise fail(f"{key}: a number, or one distribution: {{ {kinds} }}", key, "perturb")
    ((kind, parameters),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise fail(f"{key}: unknown distribution {kind!r}; use one of {kinds}", key, "perturb")
    count, form = DISTRIBUTIONS[kind]
    if (not isinstance(parameters, list) or not parameters
            or not all(_is_number(v) for v in parameters)
            or (count is not None and len(parameters) != count)):
        raise fail(f"{key}: {kind} needs its parameters {form}, got {parameters!r}", key,
                   "perturb")
    values = tuple(float(v) for v in parameters)
    if kind == "normal" and values[1] < 0:
        raise fail(f"{key}: normal's sd must be >= 0, got {values[1]:g}", key, "perturb")
    if kind == "uniform" and values[0] > values[1]:
        raise fail(f"{key}: uniform needs low <= high, got {list(values)}", key, "perturb")
    if kind == "triangular" and not values[0] <= values[1] <= values[2]:
        raise fail(f"{key}: triangular needs low <= mode <= high, got {list(values)}", key,
                   "perturb")
    return Distribution(kind, values)


def _bands(table: Any, fail: Any) -> Bands:
    if not isinstance(table, dict):
        raise fail("[metrics] is a table", "metrics")
    for key in table:
        if key not in METRIC_KEYS:
            raise fail(f"unknown metrics key {key!r}; the keys are: {', '.join(METRIC_KEYS)}",
                       key, "metrics")
    default = Bands()
    depth = _positive(table.get("depth_band_m", default.depth_m), "depth_band_m", fail,
                      "metrics")
    angle = _positive(table.get("angle_band_deg", default.angle_deg), "angle_band_deg", fail,
                      "metrics")
    tail = _positive(table.get("hold_tail_s", default.hold_tail_s), "hold_tail_s", fail,
                     "metrics")
    bound = table.get("bound", default.bound)
    if not isinstance(bound, bool):
        raise fail(f"bound is true or false, got {bound!r}", "bound", "metrics")
    return Bands(depth_m=depth, angle_deg=angle, hold_tail_s=tail, bound=bound)
