"""What the sub-commands share: locating scenarios, reporting errors, writing a run's outputs."""

from __future__ import annotations

import argparse
import difflib
import math
import sys
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path

from varact.errors import Described, ScenarioError, ValidationError, VaractError
from varact.sim import SimulationResult, load_scenario, metrics_table
from varact.sim.output import write_csv, write_json, write_text
from varact.sim.scenario import Scenario

__all__ = [
    "AllocatorList",
    "add_allocators_argument",
    "bundled_scenarios",
    "check_duration",
    "did_you_mean",
    "fail",
    "library_scenario_files",
    "parse_allocators",
    "resolve_scenario",
    "write_comparison",
    "write_run",
]

#: exit status for bad input (scenario errors, unknown names)
USAGE_ERROR = 2


def fail(message: str, status: int = USAGE_ERROR) -> int:
    """Print an error to stderr and return the exit status."""
    print(f"varact: error: {message}", file=sys.stderr)
    return status


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``" Did you mean 'qp'?"`` for the known names closest to ``name`` ("" if none is close)."""
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.5)
    if not close:
        return ""
    return " Did you mean " + " or ".join(repr(c) for c in close) + "?"


#: shipped files that are not scenarios (the documented template of every key)
NOT_SCENARIOS = ("schema",)


def bundled_scenarios() -> dict[str, Path]:
    """Scenario name (file stem) -> path, for the example scenarios shipped with varact.

    ``schema.toml`` (the documented template) is not a scenario and is left out; the
    library scenarios are :func:`library_scenario_files`.
    """
    folder = resources.files("varact") / "scenarios"
    found = {}
    for item in folder.iterdir():
        if item.name.endswith(".toml") and item.name[:-5] not in NOT_SCENARIOS:
            found[item.name[:-5]] = Path(str(item))
    return dict(sorted(found.items()))


def library_scenario_files() -> dict[str, Path]:
    """Scenario name -> path for the scenario library (``varact.sim.library``)."""
    from varact.sim.library import library_scenarios

    return library_scenarios()


def all_scenario_names() -> dict[str, Path]:
    """Every scenario runnable by name: the examples, then the library (examples win)."""
    found = dict(library_scenario_files())
    found.update(bundled_scenarios())
    return found


def resolve_scenario(name_or_path: str) -> Scenario:
    """Load a scenario from a file path, or by the name of a bundled or library scenario."""
    path = Path(name_or_path)
    if not path.exists():
        known = all_scenario_names()
        if name_or_path in known:
            path = known[name_or_path]
        elif not name_or_path.endswith(".toml"):
            raise ScenarioError(name_or_path, "<file>", "a scenario file or the name of a "
                                "bundled or library scenario (varact list shows them)",
                                "no such file",
                                did_you_mean(name_or_path, known).strip() or None)
    return load_scenario(path)


def check_duration(value: float | None, name: str = "--duration") -> float | None:
    """A duration given on the command line: ``None`` (not given) or a finite number > 0 [s]."""
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0:
        raise ValidationError(name, "a finite duration > 0 [s]", value,
                              "Leave the option out to use the scenario's own duration.")
    return float(value)


def parse_allocators(items: str | Sequence[str]) -> list[str]:
    """Allocator names from ``--allocators``: ``"a,b"``, ``["a", "b"]`` or ``["a,b", "c"]``.

    Names are separated by commas and/or given as separate arguments (the one syntax of
    every command). Raises a :class:`ValidationError` for an empty list, an empty name, a
    repeated name, or an unknown name (with the closest known names suggested).
    """
    from varact import allocation

    pieces = [items] if isinstance(items, str) else list(items)
    names: list[str] = []
    for piece in pieces:
        for part in piece.split(","):
            name = part.strip()
            if not name:
                raise ValidationError("--allocators", "allocator names separated by commas "
                                      "or spaces (e.g. qp,hqp)",
                                      Described(f"an empty name in {' '.join(pieces)!r}"),
                                      "Leave the option out for the default allocators.")
            if name in names:
                raise ValidationError("--allocators", "each allocator once", name)
            names.append(name)
    known = allocation.available()
    for name in names:
        if name not in known:
            raise ValidationError("--allocators", "names of known allocators ("
                                  + ", ".join(known) + ")", name,
                                  did_you_mean(name, known).strip() or None)
    return names


class AllocatorList(argparse.Action):
    """``--allocators a,b`` or ``--allocators a b``: checked names, a list in the namespace."""

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: D102
        try:
            setattr(namespace, self.dest, parse_allocators(values))
        except ValidationError as error:
            message = str(error)
            scenarios = [v for v in values if v.endswith(".toml") or v in all_scenario_names()]
            if scenarios:
                message += (f" ({scenarios[0]!r} is a scenario: give it before --allocators, "
                            "or separate the allocator names with commas)")
            parser.error(message)


def add_allocators_argument(parser: argparse.ArgumentParser,
                            default: Sequence[str] | None = None,
                            help: str | None = None) -> None:
    """Add ``--allocators`` with the syntax shared by every command.

    Names separated by commas, by spaces, or both (``qp,hqp``, ``qp hqp``); unknown or
    empty names are refused before anything runs, with suggestions for misspelt names.
    """
    if help is None:
        shown = ",".join(default) if default else "the command's default"
        help = f"allocators, comma- or space-separated (default: {shown})"
    parser.add_argument("--allocators", nargs="+", action=AllocatorList, metavar="NAME",
                        default=None if default is None else list(default), help=help)


def write_run(result: SimulationResult, out: Path, figures: bool = True,
              animation: bool = False) -> list[Path]:
    """Write ``metrics.json``, ``events.json``, ``timeseries.csv`` and figures into ``out``."""
    written = [
        write_json(out / "metrics.json", {"scenario": result.label,
                                          "allocator": result.allocator,
                                          "metrics": result.metrics}),
        write_json(out / "events.json", [event.as_dict() for event in result.events]),
        write_csv(out / "timeseries.csv", result.timeseries),
    ]
    if figures:
        from varact.viz import save_figures

        written += [Path(p) for p in save_figures([result], out)]
    if animation:
        from varact.viz import animate

        written.append(Path(animate(result, out / "animation.gif")))
    return written


def write_comparison(results: Sequence[SimulationResult], out: Path,
                     figures: bool = True) -> list[Path]:
    """Write the side-by-side metrics (JSON, markdown, CSV), per-run time series and figures."""
    runs = {result.allocator: result.metrics for result in results}
    written = [
        write_json(out / "metrics.json", {"scenario": results[0].label, "runs": runs}),
        write_text(out / "metrics.md", f"# {results[0].label}\n\n" + metrics_table(
            runs, markdown=True)),
    ]
    for result in results:
        written.append(write_csv(out / f"timeseries-{result.allocator}.csv", result.timeseries))
    if figures:
        from varact.viz import save_figures

        written += [Path(p) for p in save_figures(list(results), out)]
    return written


def _with_suggestion(error: VaractError) -> str:
    """The error's message, with "did you mean" for an unknown allocator name."""
    from varact.errors import UnknownAllocatorError

    message = str(error)
    if isinstance(error, UnknownAllocatorError) and "Did you mean" not in message:
        import re

        from varact import allocation

        match = re.search(r"unknown allocator '([^']*)'", message)
        if match:
            message += did_you_mean(match.group(1), allocation.available())
    return message


def guarded(function):
    """Turn a :class:`VaractError` (bad input) into a clean message and exit status 2."""
    def wrapper(args) -> int:
        try:
            return function(args)
        except VaractError as error:
            return fail(_with_suggestion(error))
    wrapper.__doc__ = function.__doc__
    return wrapper
