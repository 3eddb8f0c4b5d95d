"""Run a sweep into its result store: skip what is stored, run the rest, store as runs finish.

>>> from varact.sim.sweep import load_sweep
>>> from varact.sim.sweep_runner import run_sweep
>>> outcome = run_sweep(load_sweep("fault-time.toml"), "out/runs.parquet",
...                     workers=2)                                   # doctest: +SKIP
>>> outcome.frame.groupby("allocator")["settled"].mean()            # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from varact.sim.executors import check_executor, run_unordered
from varact.sim.store import ResultStore, column_type, store_schema
from varact.sim.sweep import TEXT_METRICS, Sweep, SweepRun, execute_run, resolve_runs

__all__ = ["SweepOutcome", "run_sweep", "sweep_schema"]

#: ``progress(ok)`` is called once per finished run (True: it completed)
ProgressCallback = Callable[[bool], None]


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    store
        The store's path.
    total
        Runs in the sweep.
    skipped
        Runs already in the store (not run again).
    ran, failed
        Runs executed now, and how many of them raised or were lost.
    frame
        The whole store as a DataFrame (this sweep's runs and any others it held).
    """

    store: Path
    total: int
    skipped: int
    ran: int
    failed: int
    frame: pd.DataFrame


def sweep_schema(sweep: Sweep, runs: Sequence[SweepRun] | None = None):
    """The store schema of ``sweep`` (parameter column types from its values)."""
    parameters = {}
    for parameter in sweep.parameters:
        values = parameter.possible_values()
        if not values and runs:
            values = [run.values[parameter.key] for run in runs]
        parameters[parameter.key] = column_type(values)
    return store_schema(parameters, sweep.metrics, TEXT_METRICS)


def _row(run: SweepRun, outcome: dict[str, Any] | None, failure: str | None) -> dict[str, Any]:
    row: dict[str, Any] = {"key": run.key, "run": run.index, "scenario": run.name,
                           "allocator": run.allocator, **run.values}
    if outcome is None:
        row.update(status="lost", error=failure, wall_time=None)
    else:
        row.update(status=outcome["status"], error=outcome["error"],
                   wall_time=outcome["wall_time"], **outcome["metrics"])
    return row


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM (a batch system's pre-emption) into KeyboardInterrupt while running."""
    try:
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_sweep(
    sweep: Sweep,
    store: str | os.PathLike,
    *,
    workers: int = 1,
    scheduler: Any = None,
    local_cluster: int | None = None,
    batch: int | None = None,
    progress: Callable[[int], ProgressCallback] | None = None,
    retry_failed: bool = False,
    fresh: bool = False,
    patience: float = 50.0,
) -> SweepOutcome:
    """Resolve and check every run of ``sweep``, then run those not in ``store`` yet.

    Parameters
    ----------
    sweep
        The sweep (:func:`varact.sim.sweep.load_sweep`).
    store
        Path of the result store (a Parquet file, created if absent).
    workers, scheduler, local_cluster, batch
        The executor (see :func:`varact.sim.executors.run_unordered`).
    progress
        ``progress(number of runs to do)`` returns a callback called with ``ok`` per run.
    retry_failed
        Also run again the stored runs that failed or were lost.
    fresh
        Delete an existing store first.
    patience
        See :class:`varact.sim.store.ResultStore`.

    Returns
    -------
    SweepOutcome

    Raises
    ------
    ValidationError
        On a bad key path, an invalid resolved scenario or bad executor options, before
        anything runs.
    """
    check_executor(workers, scheduler, local_cluster)
    runs = resolve_runs(sweep)
    path = Path(store)
    if fresh and path.exists():
        path.unlink()
    results = ResultStore(path, sweep_schema(sweep, runs), patience=patience)
    statuses = results.statuses()
    if retry_failed:
        results.discard(key for key, status in statuses.items() if status != "ok")
        statuses = {key: status for key, status in statuses.items() if status == "ok"}
    todo = [run for run in runs if run.key not in statuses]
    tick = progress(len(todo)) if progress is not None else None
    failed = 0
    ran = 0
    try:
        with _terminate_as_interrupt():
            for position, outcome, failure in run_unordered(
                    execute_run, todo, workers=workers, scheduler=scheduler,
                    local_cluster=local_cluster, batch=batch):
                row = _row(todo[position], outcome, failure)
                results.add(row)
                ran += 1
                ok = row["status"] == "ok"
                failed += not ok
                if tick is not None:
                    tick(ok)
    finally:
        results.flush()
    return SweepOutcome(path, len(runs), len(runs) - len(todo), ran, failed, results.frame())
