"""What the sub-commands share: locating scenarios, reporting errors, writing a run's outputs."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from varact.errors import VaractError
from varact.sim import SimulationResult, load_scenario, metrics_table
from varact.sim.output import write_csv, write_json, write_text
from varact.sim.scenario import Scenario

__all__ = [
    "bundled_scenarios",
    "fail",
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


def bundled_scenarios() -> dict[str, Path]:
    """Scenario name (file stem) -> path, for the scenarios shipped with varact."""
    folder = resources.files("varact") / "scenarios"
    found = {}
    for item in folder.iterdir():
        if item.name.endswith(".toml"):
            found[item.name[:-5]] = Path(str(item))
    return dict(sorted(found.items()))


def resolve_scenario(name_or_path: str) -> Scenario:
    """Load a scenario from a file path, or by the name of a bundled scenario."""
    path = Path(name_or_path)
    if not path.exists():
        bundled = bundled_scenarios()
        if name_or_path in bundled:
            path = bundled[name_or_path]
        elif not name_or_path.endswith(".toml"):
            from varact.errors import ScenarioError

            raise ScenarioError(name_or_path, "<file>", "a scenario file or one of the bundled "
                                "scenarios: " + ", ".join(bundled), "no such file")
    return load_scenario(path)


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


def guarded(function):
    """Turn a :class:`VaractError` (bad input) into a clean message and exit status 2."""
    def wrapper(args) -> int:
        try:
            return function(args)
        except VaractError as error:
            return fail(str(error))
    wrapper.__doc__ = function.__doc__
    return wrapper
