"""Sweeps: a scenario with some of its keys varied over a grid or a seeded random sample.

A sweep file is TOML with a ``[sweep]`` table. The scenario it varies is either the library
scenario (or file, relative to the sweep file) named by ``sweep.scenario``, or the scenario
tables of the sweep file itself.

.. code-block:: toml

    [sweep]
    name = "crab3-fault-time"      # default: the file's stem
    scenario = "crab3-step-loss"   # library name or file; absent: this file's own tables
    mode = "grid"                  # "grid" or "random"
    runs = 50                      # random mode: number of random samples
    seed = 1                       # random mode: seed of the sample
    duration = 30.0                # optional override of the simulated time [s]
    metrics = ["settled", "y1_rms_after_settling", "energy"]   # default: all scalar metrics

    [[sweep.parameters]]
    key = "efficiency[0].time"     # any key path of the scenario
    values = [10.0, 15.0, 20.0]    # listed values, crossed with the others (both modes)

    [[sweep.parameters]]
    key = "efficiency[0].value"
    low = 0.0                      # a range: grid mode needs num (evenly spaced values,
    high = 0.5                     # geometric with log = true); random mode draws uniformly
    num = 3                        # (log-uniformly with log = true)

    [[sweep.parameters]]
    key = "allocation.allocator"
    values = ["qp", "wls"]

A random sweep draws ``runs`` samples of its range (and ``choices``) parameters and runs each
sample with every combination of the ``values`` parameters, so allocators listed in ``values``
are compared on the same draws. Every run is resolved into a full scenario and checked by the
scenario loader (:func:`varact.sim.scenario.parse_scenario`) before anything runs: a key path
the scenario does not have fails at once, naming it. A run is identified by a hash of its
resolved scenario (:attr:`SweepRun.key`), which is how a result store recognises the runs it
already holds.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import sys
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from varact.errors import ScenarioError, ValidationError
from varact.sim.keypath import parse_key_path, set_key
from varact.sim.metrics import METRIC_NAMES
from varact.sim.scenario import parse_scenario
from varact.sim.schema import Table

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MODES",
    "SWEEP_METRICS",
    "TEXT_METRICS",
    "Parameter",
    "Sweep",
    "SweepRun",
    "execute_run",
    "library_sweeps",
    "load_sweep",
    "metric_value",
    "parameter_names",
    "parse_sweep",
    "resolve_runs",
    "run_key",
    "summarise",
]

MODES = ("grid", "random")
#: the metrics a sweep can keep: the scalar ones of a run
SWEEP_METRICS = tuple(name for name in METRIC_NAMES if name != "command_step_after_fault") \
    + ("law_switches", "stopped")
#: metrics stored as text (the others are numbers; booleans become 0 / 1)
TEXT_METRICS = ("stopped",)


@dataclass(frozen=True)
class Parameter:
    """One swept key of the scenario.

    Attributes
    ----------
    key
        Key path into the scenario (``efficiency[0].time``).
    values
        Listed values (crossed with the other parameters in both modes), or None.
    low, high
        A range (numbers), or None.
    num
        Number of evenly spaced values of the range in grid mode.
    log
        Geometric spacing (grid) / log-uniform draws (random) of the range.
    choices
        Values drawn uniformly in random mode, or None.
    """

    key: str
    values: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    num: int | None = None
    log: bool = False
    choices: tuple[Any, ...] | None = None

    @property
    def listed(self) -> bool:
        """True for a ``values`` parameter (crossed as a grid in both modes)."""
        return self.values is not None

    def grid_values(self) -> list[Any]:
        """The values of this parameter in grid mode."""
        if self.values is not None:
            return list(self.values)
        assert self.low is not None and self.high is not None and self.num is not None
        spaced = np.geomspace if self.log else np.linspace
        return [float(v) for v in spaced(self.low, self.high, self.num)]

    def draw(self, rng: np.random.Generator) -> Any:
        """One random value of this (range or choices) parameter."""
        if self.choices is not None:
            return self.choices[int(rng.integers(len(self.choices)))]
        assert self.low is not None and self.high is not None
        if self.log:
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    def possible_values(self) -> list[Any]:
        """Values known before drawing (listed, choices), empty for a random range."""
        return list(self.values or self.choices or [])


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file.

    Attributes
    ----------
    name
        Sweep name (output folder name).
    scenario
        The base scenario's parsed TOML.
    scenario_source
        Where the base scenario came from.
    parameters
        The swept keys, in file order.
    mode
        ``"grid"`` or ``"random"``.
    runs
        Random mode: number of samples (None in grid mode).
    seed
        Seed of the random sample.
    duration
        Override of the simulated time [s], or None.
    metrics
        Metric names kept per run.
    source
        The sweep file.
    """

    name: str
    scenario: dict[str, Any]
    scenario_source: str
    parameters: tuple[Parameter, ...]
    mode: str = "grid"
    runs: int | None = None
    seed: int = 0
    duration: float | None = None
    metrics: tuple[str, ...] = SWEEP_METRICS
    source: str = "<sweep>"


@dataclass(frozen=True)
class SweepRun:
    """One resolved run of a sweep: everything a worker needs, as plain data.

    Attributes
    ----------
    index
        Position in the sweep (0-based).
    key
        Hash of the resolved scenario and duration (16 hex digits).
    values
        Parameter key path -> value of this run.
    scenario
        The resolved scenario's parsed TOML.
    source
        Label of the run for messages (sweep file and run index).
    name, allocator
        The resolved scenario's name and allocator.
    duration
        Override of the simulated time [s], or None.
    metrics
        Metric names to return.
    """

    index: int
    key: str
    values: dict[str, Any]
    scenario: dict[str, Any]
    source: str
    name: str
    allocator: str
    duration: float | None = None
    metrics: tuple[str, ...] = field(default=SWEEP_METRICS)


def _parameter(table: Table, mode: str) -> Parameter:
    key = table.string("key")
    parse_key_path(table.key_path("key"), key)
    values = table.raw("values", None)
    choices = table.raw("choices", None)
    low = table.number("low", None)
    high = table.number("high", None)
    num = table.integer("num", None, low=1)
    log = table.boolean("log", False)
    table.finish()
    given = [name for name, item in (("values", values), ("choices", choices),
                                     ("low/high", low if low is not None else high))
             if item is not None]
    if len(given) != 1:
        table.error("values", "exactly one of values = [...], choices = [...] or low / high",
                    ", ".join(given) or "none of them")
    for name, items in (("values", values), ("choices", choices)):
        if items is not None and (not isinstance(items, list) or not items):
            table.error(name, "a non-empty array", items)
    if choices is not None and mode != "random":
        table.error("choices", "values = [...] in grid mode (choices are drawn in random "
                    "mode)", choices)
    if low is not None or high is not None:
        if low is None or high is None:
            table.error("high" if high is None else "low", "both low and high", "only one")
        if not low < high:
            table.error("high", f"a number > low = {low:g}", high)
        if log and low <= 0:
            table.error("low", "a number > 0 (log = true)", low)
        if mode == "grid" and num is None:
            table.error("num", "the number of values of the range in grid mode", "nothing")
        if mode == "random" and num is not None:
            table.error("num", "no num in random mode (the range is drawn from; runs gives "
                        "the number of draws)", num)
    elif num is not None or log:
        table.error("num" if num is not None else "log", "num / log only with low and high",
                    num if num is not None else log)
    return Parameter(key, tuple(values) if values is not None else None, low, high, num, log,
                     tuple(choices) if choices is not None else None)


def _base_scenario(head: Table, data: dict[str, Any], source: str) -> tuple[dict[str, Any], str]:
    name = head.string("scenario", None)
    if name is None:
        own = {key: value for key, value in data.items() if key != "sweep"}
        if "scenario" not in own:
            head.error("scenario", "a library scenario name or a scenario file, or the "
                       "scenario's own tables in the sweep file", "neither")
        return own, source
    from varact.sim.library import library_scenarios

    library = library_scenarios()
    path = Path(name)
    if not path.is_absolute() and source and Path(source).parent.joinpath(path).is_file():
        path = Path(source).parent / path
    elif name in library:
        path = library[name]
    if not path.is_file():
        head.error("scenario", "a library scenario (" + ", ".join(library) + ") or a "
                   "scenario file (relative to the sweep file)", name)
    if any(key != "sweep" for key in data):
        head.error("scenario", "either sweep.scenario or the scenario's tables in the sweep "
                   "file, not both", name)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8")), str(path)
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(str(path), "<file>", "a readable TOML file", str(error)) from None


def parse_sweep(data: dict[str, Any], source: str = "<sweep>") -> Sweep:
    """Build a :class:`Sweep` from a sweep file's parsed TOML ``data``.

    Raises
    ------
    ScenarioError
        Naming ``source`` and the key (e.g. ``sweep.parameters[1].low``) on bad input.
    """
    top = Table(data, source)
    head = top.table("sweep")
    scenario, scenario_source = _base_scenario(head, data, source)
    name = head.string("name", Path(source).stem if source != "<sweep>" else "sweep")
    mode = head.string("mode", "grid", choices=MODES)
    runs = head.integer("runs", None, low=1)
    seed = head.integer("seed", 0, low=0)
    duration = head.number("duration", None, low=0.0, low_open=True)
    metrics = head.strings("metrics", list(SWEEP_METRICS))
    for metric in metrics:
        if metric not in SWEEP_METRICS:
            head.error("metrics", "scalar metric names among " + ", ".join(SWEEP_METRICS),
                       metric)
    if not metrics:
        head.error("metrics", "at least one metric name", "an empty array")
    if mode == "random" and runs is None:
        head.error("runs", "the number of random samples (mode = 'random')", "nothing")
    if mode == "grid" and runs is not None:
        head.error("runs", "no run count in grid mode (the grid gives the runs)", runs)
    tables = head.tables("parameters")
    if not tables:
        head.error("parameters", "at least one [[sweep.parameters]] table", "none")
    parameters = tuple(_parameter(table, mode) for table in tables)
    keys = [parameter.key for parameter in parameters]
    for i, key in enumerate(keys):
        if key in keys[:i]:
            tables[i].error("key", "a key path not swept already", key)
    head.finish()
    return Sweep(name, scenario, scenario_source, parameters, mode, runs, seed, duration,
                 tuple(dict.fromkeys(metrics)), source)


def library_sweeps() -> dict[str, Path]:
    """Sweep name (file stem) -> path, for the sweeps shipped in the scenario library."""
    from varact.sim.library import library_folder

    return {path.stem: path for path in sorted((library_folder() / "sweeps").glob("*.toml"))}


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file (see the module docstring).

    Raises
    ------
    ScenarioError
        On an unreadable file, invalid TOML or a bad ``[sweep]`` table.
    """
    source = str(path)
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise ScenarioError(source, "<file>", "a readable TOML file", str(error)) from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(source, "<syntax>", "valid TOML", str(error)) from None
    return parse_sweep(data, source)


def _assignments(sweep: Sweep) -> list[dict[str, Any]]:
    listed = [p for p in sweep.parameters if p.listed]
    if sweep.mode == "grid":
        grid = [p.grid_values() for p in sweep.parameters]
        return [dict(zip([p.key for p in sweep.parameters], combo, strict=True))
                for combo in itertools.product(*grid)]
    drawn = [p for p in sweep.parameters if not p.listed]
    rng = np.random.default_rng(sweep.seed)
    assert sweep.runs is not None
    samples = [{p.key: p.draw(rng) for p in drawn} for _ in range(sweep.runs)]
    crossed = list(itertools.product(*[p.grid_values() for p in listed]))
    order = [p.key for p in sweep.parameters]
    runs = []
    for sample in samples:
        for combo in crossed:
            values = {**sample, **dict(zip([p.key for p in listed], combo, strict=True))}
            runs.append({key: values[key] for key in order})
    return runs


def run_key(scenario: dict[str, Any], duration: float | None) -> str:
    """Hash (16 hex digits) of a resolved scenario and duration: a run's identity."""
    text = json.dumps({"scenario": scenario, "duration": duration}, sort_keys=True,
                      separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _describe(values: dict[str, Any]) -> str:
    return ", ".join(f"{key} = {value!r}" for key, value in values.items())


def resolve_runs(sweep: Sweep) -> list[SweepRun]:
    """Every run of ``sweep``, each resolved into a full scenario and checked by the loader.

    Raises
    ------
    ValidationError
        Naming ``sweep.parameters[i].key`` when a key path cannot be set (an index out of
        range, a path through a value), or a :class:`ScenarioError` naming the key when the
        resolved scenario is invalid (an unknown key, a value out of range). Nothing has run.
    """
    runs: list[SweepRun] = []
    for index, values in enumerate(_assignments(sweep)):
        data = copy.deepcopy(sweep.scenario)
        for i, (key, value) in enumerate(values.items()):
            set_key(data, f"{sweep.source}: sweep.parameters[{i}].key", key, value)
        source = f"{sweep.source} (run {index}: {_describe(values)})"
        scenario = parse_scenario(data, source)
        runs.append(SweepRun(index, run_key(data, sweep.duration), values, data, source,
                             scenario.name, scenario.allocator, sweep.duration, sweep.metrics))
    keys = [run.key for run in runs]
    if len(set(keys)) != len(keys):
        first = next(run for run in runs if keys.count(run.key) > 1)
        raise ValidationError(f"{sweep.source}: sweep.parameters", "parameters giving "
                              "distinct runs", f"run {first.index} repeated "
                              f"({_describe(first.values)})",
                              "Remove repeated values (or duplicate draws of choices).")
    return runs


def metric_value(name: str, value: Any) -> Any:
    """A metric as stored: text for :data:`TEXT_METRICS`, else a float (None: not applicable)."""
    if value is None:
        return None
    if name in TEXT_METRICS:
        return str(value)
    return float(value)


def execute_run(run: SweepRun) -> dict[str, Any]:
    """Run one resolved run here; an exception is recorded in the returned row, not raised.

    Returns
    -------
    dict
        ``key``, ``status`` (``"ok"`` / ``"failed"``), ``error`` (text or None),
        ``wall_time`` and ``cpu_time`` (of this thread) [s], and ``metrics`` (name -> value,
        see :func:`metric_value`).
    """
    started = time.perf_counter()
    started_cpu = time.thread_time()
    try:
        scenario = parse_scenario(run.scenario, run.source)
        result = scenario.run(progress=False, duration=run.duration)
        metrics = {name: metric_value(name, result.metrics.get(name)) for name in run.metrics}
        status, error = "ok", None
    except Exception as exception:  # a sweep stores a broken run, it does not stop
        lines = traceback.format_exception(type(exception), exception, exception.__traceback__)
        metrics, status, error = {}, "failed", "".join(lines[-3:]).strip()
    return {"key": run.key, "status": status, "error": error,
            "wall_time": time.perf_counter() - started,
            "cpu_time": time.thread_time() - started_cpu, "metrics": metrics}


def parameter_names(sweep: Sweep) -> list[str]:
    """The swept key paths (column names of the store)."""
    return [parameter.key for parameter in sweep.parameters]


def summarise(runs: Sequence[SweepRun]) -> str:
    """One line per run (index, key, values): for ``varact sweep --dry-run``."""
    return "\n".join(f"{run.index:5d}  {run.key}  {run.allocator:14s} {_describe(run.values)}"
                     for run in runs)
