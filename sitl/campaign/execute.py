"""A campaign's runs: their seeds, one run in process (`run_one`), and the executors.

Run i's randomness comes from child i of `numpy.random.SeedSequence(scenario.seed).spawn(N)`,
rebuilt in the worker from its entropy and spawn key: a generator on it draws the
perturbations (in sitl.perturb.KEYS order), and its first 64-bit word is the plant's
`--seed`. So a row depends only on the scenario and i, never on the executor, the worker or the
order in which runs finish, and its `replay` command flies the same run alone (the scenario's
parameters and later depth targets included: `--param`, `--target-depth-at`). With the
scenario's `bound = true` a run also computes its move's physical bound on its own plant, or
takes it from the same run of an earlier campaign (`Job.earlier`) when the plant and the move
are the same.

`run_one` never raises: a run that raises or passes its wall-clock limit comes back as a
failed row with its seed and the traceback. `execute` hands the runs to a
`ProcessPoolExecutor` (one worker per core unless told) or to a Dask distributed cluster (a
scheduler's address, or a `LocalCluster`), and calls back with each row as it comes.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import logging
import os
import shlex
import signal
import tempfile
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.model.vehicle import load_vehicle
from sitl import perturb
from sitl.campaign.metrics import (
    BoundMove,
    TraceRecorder,
    bound_move,
    compute_metrics,
    depth_move,
    move_bound_s,
)
from sitl.campaign.scenario import Scenario
from sitl.headless import GcsActions
from sitl.inprocess import InProcessRun
from sitl.plant import Plant
from sitl.runner import RunnerConfig

Row = dict[str, Any]


@dataclass(frozen=True, slots=True)
class Job:
    """One run of a campaign.

    Attributes:
        index: its number, 0..N-1.
        entropy: the root SeedSequence's entropy (the scenario's seed).
        spawn_key: this run's spawn key.
        scenario: what it flies.
        earlier: the same run's row of an earlier campaign (`--bounds-from`): its bound is
            taken when its plant and its bound's move are this run's, rather than computed.
    """

    index: int
    entropy: int
    spawn_key: tuple[int, ...]
    scenario: Scenario
    earlier: Row | None = None


def jobs(scenario: Scenario, count: int, earlier: dict[int, Row] | None = None) -> list[Job]:
    """The campaign's N runs, seeded from SeedSequence(scenario.seed).spawn(count), each with
    its row of an earlier campaign when given (by run number)."""
    children = np.random.SeedSequence(scenario.seed).spawn(count)
    known = earlier or {}
    return [Job(index, scenario.seed, tuple(int(k) for k in child.spawn_key), scenario,
                _bound_of(known.get(index)))
            for index, child in enumerate(children)]


def _bound_of(row: Row | None) -> Row | None:
    """What `run_one` needs of an earlier row to reuse its bound, or None (it has none)."""
    if row is None or not isinstance(row.get("bound_move"), dict):
        return None
    return {"perturbation": row.get("perturbation"), "bound_move": row["bound_move"],
            "move_bound_s": (row.get("metrics") or {}).get("move_bound_s")}


def _bound_s(job: Job, values: dict[str, float], plant: Plant, problem: BoundMove
             ) -> float | None:
    """The move's bound: the earlier campaign's for the same plant and move, else computed."""
    earlier = job.earlier
    if earlier is not None and earlier["perturbation"] == values \
            and earlier["bound_move"] == dataclasses.asdict(problem):
        value = earlier["move_bound_s"]
        return float(value) if isinstance(value, int | float) else None
    return move_bound_s(plant, problem)


def draw(job: Job) -> tuple[int, dict[str, float]]:
    """The run's plant seed and perturbation values."""
    sequence = np.random.SeedSequence(job.entropy, spawn_key=job.spawn_key)
    plant_seed = int(sequence.generate_state(1, np.uint64)[0])
    rng = np.random.default_rng(sequence)
    values = {key: distribution.draw(rng) for key, distribution in job.scenario.perturb.items()}
    return plant_seed, values


def replay_command(scenario: Scenario, plant_seed: int, values: dict[str, float]) -> str:
    """The `reefglider-sitl` command that flies this run alone (in process; `--speedup max`
    with an empty --data-dir flies the same run through the daemon)."""
    argv = ["reefglider-sitl", "--in-process", "--seed", str(plant_seed), "--duration",
            f"{scenario.duration_s:g}"]
    if scenario.vehicle_file is not None:
        argv += ["--vehicle", str(scenario.vehicle_file)]
    if scenario.start_depth_m is not None:
        argv += ["--start-depth", f"{scenario.start_depth_m!r}"]
    for name, value in scenario.params.items():
        argv += ["--param", f"{name}={value!r}"]
    if scenario.mission is not None:
        argv += ["--mission", str(scenario.mission)]
    else:
        argv += ["--arm"]
        if scenario.mode is not None:
            argv += ["--mode", scenario.mode.name]
    if scenario.target_depth_m is not None:
        argv += ["--target-depth", f"{scenario.target_depth_m!r}"]
    if scenario.target_attitude_deg is not None:
        roll, pitch = scenario.target_attitude_deg
        argv += [f"--target-attitude={roll!r},{pitch!r}"]
    for at_s, depth_m in scenario.depth_targets_at:
        argv += ["--target-depth-at", f"{at_s!r}:{depth_m!r}"]
    if values:
        argv += ["--perturb", perturb.format_values(values)]
    return shlex.join(argv)


def _config(scenario: Scenario, plant_seed: int, values: dict[str, float],
            data_dir: Path) -> RunnerConfig:
    plant = perturb.plant_config(values)
    mission = scenario.mission_items
    actions = GcsActions(params=tuple(scenario.params.items()), arm=mission is None,
                         mode=scenario.mode, target_depth_m=scenario.target_depth_m,
                         target_attitude_deg=scenario.target_attitude_deg, mission=mission,
                         mission_file=scenario.mission,
                         depth_targets_at=scenario.depth_targets_at)
    return RunnerConfig(
        speedup=None, seed=plant_seed, duration_s=scenario.duration_s,
        vehicle_file=scenario.vehicle_file, water_density_kg_m3=plant.water_density_kg_m3,
        start_depth_m=scenario.start_depth_m, actions=actions, data_dir=data_dir,
        perturbation=plant.perturbation, current_ned_m_s=plant.current_ned_m_s)


def run_one(job: Job) -> Row:
    """Fly one run in process; its row (never raises)."""
    # The endpoint logs the vehicle's texts for the daemon's log file (PreArm: ... at CRITICAL);
    # a campaign's row is its record, and errors come back in it as tracebacks.
    logging.getLogger("autopilot").setLevel(logging.CRITICAL + 1)
    scenario = job.scenario
    seed: dict[str, Any] = {"entropy": job.entropy, "spawn_key": list(job.spawn_key)}
    row: Row = {"run": job.index, "status": "failed", "seed": seed,
                "params": dict(scenario.params)}
    try:
        plant_seed, values = draw(job)
        seed["plant_seed"] = plant_seed
        row["perturbation"] = values
        row["replay"] = replay_command(scenario, plant_seed, values)
        total = 0 if scenario.mission_items is None else len(scenario.mission_items)
        with tempfile.TemporaryDirectory(prefix="reefglider-campaign-") as empty:
            config = _config(scenario, plant_seed, values, Path(empty))
            plant = Plant(load_vehicle(scenario.vehicle_file), config.plant_config())
            recorder = TraceRecorder(total, plant)
            result = InProcessRun(config, lambda line: None, tick_log=False, observer=recorder,
                                  wall_limit_s=scenario.timeout_s).run()
        trace = recorder.trace()
        move = depth_move(trace, scenario.bands) if scenario.bands.bound else None
        bound_s = None
        if move is not None:
            problem = bound_move(trace, move)
            row["bound_move"] = dataclasses.asdict(problem)
            bound_s = _bound_s(job, values, plant, problem)
        metrics = compute_metrics(trace, scenario.bands, bound_s)
        metrics["mission_items_reached"] = result.items_reached if total else None
        row["status"] = "ok"
        row["end"] = result.reason.value if result.failure is None else result.failure
        row["metrics"] = metrics
    except Exception:  # a failed run is a row, and the campaign goes on
        row["error"] = traceback.format_exc()
    return row


def _failed_row(job: Job, error: str) -> Row:
    """A run whose worker died or whose task failed outside `run_one`."""
    return {"run": job.index, "status": "failed",
            "seed": {"entropy": job.entropy, "spawn_key": list(job.spawn_key)},
            "params": dict(job.scenario.params), "error": error}


def _ignore_sigint() -> None:
    """In a pool worker: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@dataclass(frozen=True, slots=True)
class Executor:
    """Where the runs go.

    Attributes:
        workers: processes (None: one per core; with a scheduler: ignored).
        scheduler: a Dask scheduler's address (tcp://HOST:8786), or None.
        dask_local: start a Dask LocalCluster here.
    """

    workers: int | None = None
    scheduler: str | None = None
    dask_local: bool = False

    def describe(self) -> str:
        """For the summary."""
        if self.scheduler is not None:
            return f"Dask cluster at {self.scheduler}"
        if self.dask_local:
            return f"Dask LocalCluster, {self.worker_count()} workers"
        return f"process pool, {self.worker_count()} workers"

    def worker_count(self) -> int:
        """The local workers (one per core by default)."""
        return self.workers or os.cpu_count() or 1


def execute(runs: Iterable[Job], executor: Executor, on_row: Callable[[Row], None]) -> None:
    """Run every job, calling on_row with each row as it finishes (in finishing order).

    Raises:
        KeyboardInterrupt: Ctrl-C: the workers are stopped; the rows already passed on stay.
        ImportError: a Dask executor without the `cluster` extra installed.
    """
    pending = list(runs)
    if executor.scheduler is not None or executor.dask_local:
        _execute_dask(pending, executor, on_row)
    else:
        _execute_pool(pending, executor, on_row)


def _execute_pool(runs: list[Job], executor: Executor, on_row: Callable[[Row], None]) -> None:
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=executor.worker_count(),
                                                  initializer=_ignore_sigint)
    try:
        futures = {pool.submit(run_one, job): job for job in runs}
        for future in concurrent.futures.as_completed(futures):
            try:
                row = future.result()
            except Exception as exc:  # the worker process died: BrokenProcessPool and kin
                row = _failed_row(futures[future], f"{type(exc).__name__}: {exc}")
            on_row(row)
    except BaseException:
        workers = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in workers:
            process.terminate()  # running workers do not stop for a cancel
        raise
    pool.shutdown(wait=True)


def _execute_dask(runs: list[Job], executor: Executor, on_row: Callable[[Row], None]) -> None:
    try:
        import distributed
    except ImportError as exc:
        raise ImportError("Dask executors need the cluster extra: pip install "
                          "'reefglider-autopilot[cluster]' (distributed)") from exc
    with contextlib.ExitStack() as stack:
        if executor.scheduler is not None:
            client = stack.enter_context(contextlib.closing(
                distributed.Client(executor.scheduler)))
        else:
            cluster = stack.enter_context(contextlib.closing(distributed.LocalCluster(
                n_workers=executor.worker_count(), threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR)))
            client = stack.enter_context(contextlib.closing(distributed.Client(cluster)))
        futures = {client.submit(run_one, job, pure=False): job for job in runs}
        try:
            for future in distributed.as_completed(list(futures)):
                try:
                    row = future.result()
                except Exception as exc:  # a lost worker, a task Dask gave up on
                    row = _failed_row(futures[future], f"{type(exc).__name__}: {exc}")
                on_row(row)
        except BaseException:
            client.cancel(list(futures))
            raise


def rows_in_order(rows: Iterable[Row]) -> Iterator[Row]:
    """Rows by run number (a results file is in finishing order)."""
    return iter(sorted(rows, key=lambda row: int(row["run"])))
