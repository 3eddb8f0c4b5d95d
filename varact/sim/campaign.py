"""Campaigns: many (scenario, allocator) runs, serially, in local processes or on Dask.

A run is described by a :class:`RunSpec` that carries the scenario file's *text* (not a path
or live objects), so it can be executed anywhere varact is installed: in this process, in a
local worker process (:class:`concurrent.futures.ProcessPoolExecutor`) or on the workers of a
Dask cluster (``scheduler="tcp://host:8786"``; needs the optional extra ``varact[dask]``).
The results come back in the order of the specs, whatever executed them.

>>> from varact.sim.campaign import run_library
>>> campaign = run_library(["crab3-face-point"], ["qp"], duration=1.0)  # doctest: +SKIP
>>> campaign.get("crab3-face-point", "qp").result.metrics["settled"]    # doctest: +SKIP
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from varact._validation import check_positive
from varact.errors import ValidationError, VaractError
from varact.sim.result import SimulationResult
from varact.sim.scenario import Scenario, parse_scenario_text, read_scenario_text

__all__ = [
    "TIMING_METRICS",
    "Campaign",
    "CampaignRun",
    "LostWork",
    "RunSpec",
    "execute",
    "make_specs",
    "parallel_map",
    "run_library",
    "run_specs",
]

#: metrics that measure wall time: they differ between two executions of the same run
TIMING_METRICS = ("alloc_time_median_us", "alloc_time_p99_us")

_T = TypeVar("_T")
_R = TypeVar("_R")


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: a scenario (as TOML text) with one allocator.

    Attributes
    ----------
    scenario
        Scenario name.
    text
        The scenario file's TOML text.
    source
        Where the text came from (for error messages).
    allocator
        Registered allocator name.
    duration
        Simulated time [s]; None: the scenario's own.
    """

    scenario: str
    text: str
    source: str
    allocator: str
    duration: float | None = None

    def load(self) -> Scenario:
        """Parse the scenario (raises :class:`~varact.errors.ScenarioError` if invalid)."""
        return parse_scenario_text(self.text, self.source)


@dataclass
class CampaignRun:
    """The outcome of one :class:`RunSpec`.

    Attributes
    ----------
    scenario, allocator
        What was run.
    result
        The :class:`~varact.sim.result.SimulationResult`; None when the run raised.
    error
        The exception (type and message, with the traceback's last lines) when it raised.
    wall_time
        Wall-clock time of the run [s].
    attempts
        How many times it was started: more than 1 when a worker process died under it (or
        under another run of the same pool) and it was run again.
    """

    scenario: str
    allocator: str
    result: SimulationResult | None
    error: str | None = None
    wall_time: float = 0.0
    attempts: int = 1

    @property
    def ok(self) -> bool:
        """True when the run completed (whatever its metrics say)."""
        return self.error is None and self.result is not None


@dataclass
class Campaign:
    """All runs of a campaign, in the order they were specified.

    Attributes
    ----------
    runs
        One :class:`CampaignRun` per spec.
    descriptions
        Scenario name -> its description.
    """

    runs: list[CampaignRun]
    descriptions: dict[str, str] = field(default_factory=dict)

    @property
    def scenarios(self) -> list[str]:
        """Scenario names, in first-seen order."""
        return list(dict.fromkeys(run.scenario for run in self.runs))

    @property
    def allocators(self) -> list[str]:
        """Allocator names, in first-seen order."""
        return list(dict.fromkeys(run.allocator for run in self.runs))

    @property
    def failures(self) -> list[CampaignRun]:
        """The runs that raised (or were lost to dead worker processes on every attempt)."""
        return [run for run in self.runs if not run.ok]

    @property
    def retried(self) -> list[CampaignRun]:
        """The runs started more than once (a worker process died before they finished)."""
        return [run for run in self.runs if run.attempts > 1]

    def get(self, scenario: str, allocator: str) -> CampaignRun:
        """The run of ``scenario`` with ``allocator``.

        Raises
        ------
        ValidationError
            Naming ``scenario`` / ``allocator`` when the campaign has no such run.
        """
        for run in self.runs:
            if run.scenario == scenario and run.allocator == allocator:
                return run
        if scenario not in self.scenarios:
            raise ValidationError("scenario", "one of " + ", ".join(self.scenarios), scenario)
        raise ValidationError("allocator", f"an allocator run on {scenario!r}: " + ", ".join(
            run.allocator for run in self.runs if run.scenario == scenario), allocator)

    def results(self, scenario: str) -> list[SimulationResult]:
        """The completed results of one scenario, one per allocator."""
        return [run.result for run in self.runs
                if run.scenario == scenario and run.result is not None]


def _scenario_files(scenarios: Mapping[str, str | Path] | Sequence[str | Path] | None
                    ) -> dict[str, Path]:
    from varact.sim.library import library_scenarios

    library = library_scenarios()
    if scenarios is None:
        return library
    if isinstance(scenarios, Mapping):
        return {str(name): Path(path) for name, path in scenarios.items()}
    if isinstance(scenarios, (str, Path)):
        raise ValidationError("scenarios", "a sequence of scenario names or paths",
                              scenarios, "Wrap a single scenario in a list.")
    found: dict[str, Path] = {}
    for item in scenarios:
        if isinstance(item, str) and item in library:
            found[item] = library[item]
            continue
        path = Path(item)
        if not path.is_file():
            raise ValidationError("scenarios", "library scenario names or existing files ("
                                  + ", ".join(library) + ")", item)
        found[path.stem] = path
    if not found:
        raise ValidationError("scenarios", "at least one scenario", "an empty sequence")
    return found


def make_specs(
    scenarios: Mapping[str, str | Path] | Sequence[str | Path] | None = None,
    allocators: Sequence[str] | None = None,
    duration: float | None = None,
) -> list[RunSpec]:
    """Build the specs of a campaign: every scenario with every allocator.

    Parameters
    ----------
    scenarios
        Library scenario names and/or TOML file paths, or a mapping name -> path; default the
        whole library (:func:`varact.sim.library.library_scenarios`).
    allocators
        Registered allocator names; default each scenario's ``[allocation] compare`` list.
    duration
        Override of the simulated time [s] of every run.

    Raises
    ------
    ValidationError
        Naming ``scenarios``, ``allocators`` or ``duration`` on bad input; a
        :class:`~varact.errors.ScenarioError` for a file that does not load.
    """
    from varact import allocation

    if duration is not None:
        duration = check_positive("duration", duration)
    known = allocation.available()
    if allocators is not None:
        if isinstance(allocators, str):
            raise ValidationError("allocators", "a sequence of allocator names", allocators,
                                  "Wrap a single name in a list.")
        allocators = list(allocators)
        if not allocators:
            raise ValidationError("allocators", "at least one allocator name", "an empty list")
        for name in allocators:
            if name not in known:
                raise ValidationError("allocators", "registered names among " + ", ".join(known),
                                      name)
    specs = []
    for path in _scenario_files(scenarios).values():
        text = read_scenario_text(path)
        scenario = parse_scenario_text(text, str(path))  # fail early if invalid
        names = allocators if allocators is not None else scenario.compare
        specs += [RunSpec(scenario.name, text, str(path), allocator, duration)
                  for allocator in names]
    return specs


def execute(spec: RunSpec) -> CampaignRun:
    """Run one spec here and now; an exception is recorded in the run, not raised."""
    started = time.perf_counter()
    try:
        scenario = spec.load()
        result = scenario.run(spec.allocator, duration=spec.duration, progress=False)
    except Exception as error:  # a campaign reports a broken run, it does not stop
        lines = traceback.format_exception(type(error), error, error.__traceback__)
        text = "".join(lines[-3:]).strip()
        return CampaignRun(spec.scenario, spec.allocator, None, text,
                           time.perf_counter() - started)
    return CampaignRun(spec.scenario, spec.allocator, result, None,
                       time.perf_counter() - started)


def _check_workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValidationError("workers", "a positive integer (number of local processes)",
                              workers)
    return workers


class LostWork(NamedTuple):
    """An item whose worker process died, on every attempt (see :func:`parallel_map`)."""

    error: str
    attempts: int


def _notify(results: Iterable[_R], on_result: Callable[[_R], None] | None) -> Iterable[_R]:
    for result in results:
        if on_result is not None:
            on_result(result)
        yield result


def _pool_round(function: Callable[[_T], _R], items: list[_T], workers: int,
                on_result: Callable[[_R], None] | None = None) -> list[_R | BaseException]:
    """One pass in a fresh pool: each item's result, or the exception of its future.

    A worker that dies (killed, out of memory, a crash in a C extension) breaks the whole
    pool: the items it had not finished raise :class:`BrokenProcessPool`, while the results
    that were already done are kept.
    """
    outcomes: list[Any] = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        futures = {pool.submit(function, item): index for index, item in enumerate(items)}
        for future in as_completed(futures):  # report each result as soon as it is back
            try:
                result = future.result()
            except BrokenProcessPool as error:
                outcomes[futures[future]] = error
                continue
            if on_result is not None:
                on_result(result)
            outcomes[futures[future]] = result
    return outcomes


def _isolated(function: Callable[[_T], _R], item: _T) -> _R | BaseException:
    """Run one item in a process of its own: its death cannot take another item down."""
    with ProcessPoolExecutor(max_workers=1) as pool:
        try:
            return pool.submit(function, item).result()
        except BrokenProcessPool as error:
            return error


def _local_map(function: Callable[[_T], _R], items: list[_T], workers: int, retries: int,
               on_result: Callable[[_R], None] | None = None
               ) -> tuple[list[_R | LostWork], list[int]]:
    """Run ``items`` in local processes; retry the ones lost to a dead worker.

    The first pass shares a pool of ``workers`` processes. A dead worker breaks that pool, so
    the items it had not finished are lost whichever process they were on; each retry runs
    every lost item in a process of its own (``workers`` at a time), so an item that kills
    its worker every time is lost alone. Returns each item's result (or :class:`LostWork`)
    and how many times it was started.
    """
    results: list[Any] = [None] * len(items)
    attempts = [0] * len(items)
    pending = list(range(len(items)))
    attempt = 0
    while pending:
        attempt += 1
        if attempt == 1:
            outcomes = _pool_round(function, [items[i] for i in pending], workers, on_result)
        else:
            with ThreadPoolExecutor(max_workers=min(workers, len(pending))) as threads:
                outcomes = list(threads.map(lambda i: _isolated(function, items[i]), pending))
        lost = []
        for index, outcome in zip(pending, outcomes, strict=True):
            attempts[index] = attempt
            if isinstance(outcome, BrokenProcessPool):
                lost.append(index)
                results[index] = LostWork(
                    f"WorkerLost: its worker process died on each of {attempt} attempts "
                    f"({outcome})", attempt)
            elif isinstance(outcome, BaseException):
                raise outcome
            else:
                results[index] = outcome
                if attempt > 1 and on_result is not None:
                    on_result(outcome)
        pending = lost if attempt <= retries else []
    return results, attempts


def _check_retries(retries: int) -> int:
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValidationError("retries", "an integer >= 0 (extra attempts of lost items)",
                              retries)
    return retries


def parallel_map(function: Callable[[_T], _R], items: Sequence[_T], *, workers: int = 1,
                 scheduler: Any = None, retries: int = 1,
                 on_lost: Callable[[_T, LostWork], _R] | None = None,
                 on_result: Callable[[_R], None] | None = None) -> list[_R]:
    """Apply a picklable top-level ``function`` to ``items``, keeping their order.

    Serially when ``workers == 1`` and no ``scheduler``; in ``workers`` local processes;
    or on the Dask cluster at ``scheduler`` (an address such as ``"tcp://host:8786"``, or a
    connected ``dask.distributed.Client``).

    In local processes, a worker that dies takes down the pool; the results already finished
    are kept, and the unfinished items run again in a fresh pool, up to ``retries`` more
    times (default once). An item still lost after that becomes ``on_lost(item, lost)``
    (a :class:`LostWork` with the error and the attempts); without ``on_lost`` a
    :class:`~varact.errors.VaractError` lists the lost items. On Dask, one item per task,
    the scheduler re-runs the task of a dead worker elsewhere (``retries`` does not apply:
    ``distributed.scheduler.allowed-failures`` does); an item whose workers all died is lost.
    ``on_result(result)`` is called as each result comes back, in completion order (for
    progress reporting).
    """
    workers = _check_workers(workers)
    retries = _check_retries(retries)
    items = list(items)
    if scheduler is not None:
        if workers != 1:
            raise ValidationError("workers", "1 when a Dask scheduler is given (the cluster "
                                  "has its own workers)", workers)
        results = _dask_map(function, items, scheduler, on_result, on_lost)
    elif workers == 1 or len(items) <= 1:
        return list(_notify(map(function, items), on_result))
    else:
        results, _ = _local_map(function, items, workers, retries, on_result)
    lost = [i for i, result in enumerate(results) if isinstance(result, LostWork)]
    if lost and on_lost is None:
        raise VaractError(f"{len(lost)} of {len(items)} items were lost to dead workers "
                          f"(indices {lost}): {results[lost[0]].error}")
    return [on_lost(item, result) if isinstance(result, LostWork) else result  # type: ignore
            for item, result in zip(items, results, strict=True)]


def _dask_map(function: Callable[[_T], _R], items: list[_T], scheduler: Any,
              on_result: Callable[[_R], None] | None = None,
              on_lost: Callable[[_T, LostWork], _R] | None = None) -> list[_R | LostWork]:
    """Run ``items`` one per task on a Dask cluster; ``on_result`` as each one finishes.

    A task whose workers all died (``KilledWorker``, after the scheduler's
    ``allowed-failures`` re-runs) becomes ``on_lost(item, lost)`` (reported to
    ``on_result`` like the others), or stays a :class:`LostWork` without ``on_lost``.
    """
    from varact.sim.executors import check_executor, dask_client, dask_outcomes

    check_executor(scheduler=scheduler)
    results: list[Any] = [None] * len(items)
    if not items:
        return results
    with dask_client(scheduler) as client:
        for position, result, failure, attempts in dask_outcomes(function, items, client,
                                                                 batch=1):
            if failure is not None:
                lost = LostWork(failure, attempts)
                if on_lost is None:
                    results[position] = lost
                    continue
                result = on_lost(items[position], lost)
            results[position] = result
            if on_result is not None:
                on_result(result)
    return results


def _lost_run(spec: RunSpec, lost: LostWork) -> CampaignRun:
    return CampaignRun(spec.scenario, spec.allocator, None, lost.error, 0.0, lost.attempts)


def run_specs(specs: Iterable[RunSpec], *, workers: int = 1,
              scheduler: Any = None, retries: int = 1,
              on_result: Callable[[CampaignRun], None] | None = None) -> list[CampaignRun]:
    """Execute specs (see :func:`parallel_map` for the keywords).

    A run whose local worker process died is run again (``retries`` times, default once);
    the finished runs are kept, and a run lost on every attempt is a failed
    :class:`CampaignRun` whose error says so (``attempts`` counts the tries).
    """
    specs = list(specs)
    workers = _check_workers(workers)
    retries = _check_retries(retries)
    if scheduler is None and workers != 1 and len(specs) > 1:
        results, attempts = _local_map(execute, specs, workers, retries, on_result)
        runs = []
        for spec, result, count in zip(specs, results, attempts, strict=True):
            if isinstance(result, LostWork):
                run = _lost_run(spec, result)
                if on_result is not None:
                    on_result(run)
            else:
                run = result
            run.attempts = count
            runs.append(run)
        return runs
    return parallel_map(execute, specs, workers=workers, scheduler=scheduler,
                        retries=retries, on_lost=_lost_run, on_result=on_result)


def run_library(
    scenarios: Mapping[str, str | Path] | Sequence[str | Path] | None = None,
    allocators: Sequence[str] | None = None,
    *,
    duration: float | None = None,
    workers: int = 1,
    scheduler: Any = None,
    retries: int = 1,
    progress: Callable[[int], Callable[[CampaignRun], None]] | None = None,
) -> Campaign:
    """Run scenarios (default: the whole library) with allocators and collect the results.

    Parameters
    ----------
    scenarios, allocators, duration
        As for :func:`make_specs`.
    workers
        Number of local processes (1: serially, in this process).
    scheduler
        Dask scheduler address (or a ``dask.distributed.Client``): run on that cluster
        instead (its workers need varact installed). Requires ``varact[dask]``.
    retries
        Extra attempts of runs lost to a dead local worker process (default 1).
    progress
        ``progress(number of runs)`` returns a callback called with each finished run.

    Returns
    -------
    Campaign
        Every run, in scenario-then-allocator order; failed runs carry their error (a run
        lost to dead workers on every attempt says so), retried runs their ``attempts``.
    """
    _check_workers(workers)
    specs = make_specs(scenarios, allocators, duration)
    runs = run_specs(specs, workers=workers, scheduler=scheduler, retries=retries,
                     on_result=progress(len(specs)) if progress is not None else None)
    descriptions = {}
    for spec in specs:
        if spec.scenario not in descriptions:
            descriptions[spec.scenario] = spec.load().description
    return Campaign(runs, descriptions)
