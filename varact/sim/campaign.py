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

import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from varact._validation import check_positive
from varact.errors import ValidationError
from varact.sim.result import SimulationResult
from varact.sim.scenario import Scenario, parse_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "TIMING_METRICS",
    "Campaign",
    "CampaignRun",
    "RunSpec",
    "execute",
    "make_specs",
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
        return parse_scenario(tomllib.loads(self.text), self.source)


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
    """

    scenario: str
    allocator: str
    result: SimulationResult | None
    error: str | None = None
    wall_time: float = 0.0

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
        """The runs that raised."""
        return [run for run in self.runs if not run.ok]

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
        text = path.read_text(encoding="utf-8")
        scenario = parse_scenario(tomllib.loads(text), str(path))  # fail early if invalid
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


def _notify(results: Iterable[_R], on_result: Callable[[_R], None] | None) -> Iterable[_R]:
    for result in results:
        if on_result is not None:
            on_result(result)
        yield result


def parallel_map(function: Callable[[_T], _R], items: Sequence[_T], *, workers: int = 1,
                 scheduler: Any = None, on_result: Callable[[_R], None] | None = None
                 ) -> list[_R]:
    """Apply a picklable top-level ``function`` to ``items``, keeping their order.

    Serially when ``workers == 1`` and no ``scheduler``; in ``workers`` local processes;
    or on the Dask cluster at ``scheduler`` (an address such as ``"tcp://host:8786"``, or a
    connected ``dask.distributed.Client``). ``on_result(result)`` is called as each result
    comes back (for progress reporting).
    """
    workers = _check_workers(workers)
    items = list(items)
    if scheduler is not None:
        if workers != 1:
            raise ValidationError("workers", "1 when a Dask scheduler is given (the cluster "
                                  "has its own workers)", workers)
        return list(_notify(_dask_map(function, items, scheduler), on_result))
    if workers == 1 or len(items) <= 1:
        return list(_notify(map(function, items), on_result))
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        return list(_notify(pool.map(function, items), on_result))


def _dask_map(function: Callable[[_T], _R], items: list[_T], scheduler: Any) -> list[_R]:
    if hasattr(scheduler, "map") and hasattr(scheduler, "gather"):
        futures = scheduler.map(function, items, pure=False)
        return list(scheduler.gather(futures))
    if not isinstance(scheduler, str) or not scheduler:
        raise ValidationError("scheduler", "a Dask scheduler address (e.g. "
                              "'tcp://127.0.0.1:8786') or a dask.distributed.Client", scheduler)
    try:
        from dask.distributed import Client
    except ImportError as error:
        raise ImportError(
            "running a campaign on a Dask cluster needs dask.distributed, which is not "
            "installed: pip install 'varact[dask]'") from error
    with Client(scheduler) as client:
        futures = client.map(function, items, pure=False)
        return list(client.gather(futures))


def run_specs(specs: Iterable[RunSpec], *, workers: int = 1, scheduler: Any = None,
              on_result: Callable[[CampaignRun], None] | None = None) -> list[CampaignRun]:
    """Execute specs (see :func:`parallel_map` for ``workers``, ``scheduler``, ``on_result``)."""
    return parallel_map(execute, list(specs), workers=workers, scheduler=scheduler,
                        on_result=on_result)


def run_library(
    scenarios: Mapping[str, str | Path] | Sequence[str | Path] | None = None,
    allocators: Sequence[str] | None = None,
    *,
    duration: float | None = None,
    workers: int = 1,
    scheduler: Any = None,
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
    progress
        ``progress(number of runs)`` returns a callback called with each finished run.

    Returns
    -------
    Campaign
        Every run, in scenario-then-allocator order; failed runs carry their error.
    """
    _check_workers(workers)
    specs = make_specs(scenarios, allocators, duration)
    runs = run_specs(specs, workers=workers, scheduler=scheduler,
                     on_result=progress(len(specs)) if progress is not None else None)
    descriptions = {}
    for spec in specs:
        if spec.scenario not in descriptions:
            descriptions[spec.scenario] = spec.load().description
    return Campaign(runs, descriptions)
