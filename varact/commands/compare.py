"""``varact compare``: one scenario with several allocators, or the whole library (``--all``).

``varact compare SCENARIO --allocators a,b`` runs one scenario side by side;
``varact compare --all [--out DIR]`` runs every scenario of the library
(:mod:`varact.sim.library`) with every allocator of its ``compare`` list (or ``--allocators``)
and writes ``summary.md``, ``summary.csv`` and one figure per scenario.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from varact.commands._common import (
    add_allocators_argument,
    fail,
    guarded,
    resolve_scenario,
    write_comparison,
)
from varact.commands._output import output_folder
from varact.sim import metrics_table


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    parser = subparsers.add_parser(
        "compare", help="run a scenario (or the whole library) with several allocators",
        description="Run one scenario with each allocator and print one metrics table, or "
                    "with --all run the scenario library and write summary.md, summary.csv "
                    "and one figure per scenario.")
    parser.add_argument("scenario", nargs="?",
                        help="scenario file (or bundled scenario name); omit with --all")
    parser.add_argument("--all", action="store_true",
                        help="run every scenario of the library (varact.sim.library)")
    add_allocators_argument(parser, help="allocators, comma- or space-separated (default: "
                            "each scenario's [allocation] compare list)")
    parser.add_argument("--out", type=Path, help="output folder, new or empty (default "
                        "./varact-runs/NAME, or ./varact-runs/library with --all, replaced on "
                        "each run); checked before the runs")
    parser.add_argument("--force", action="store_true",
                        help="replace a non-empty --out folder (atomically, once every file "
                        "is written)")
    parser.add_argument("--duration", type=float, help="override the duration [s]")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--workers", type=int, default=1,
                        help="with --all: number of local processes (default 1)")
    parser.add_argument("--scheduler", help="with --all: Dask scheduler address "
                        "(e.g. tcp://host:8786); needs varact[dask]")


def _names(args: argparse.Namespace) -> list[str] | None:
    return list(args.allocators) if args.allocators else None


def _run_all(args: argparse.Namespace) -> int:
    from varact.sim.campaign import run_library
    from varact.sim.summary import summary_frame, summary_markdown, write_summary

    if args.scenario:
        return fail("give either a scenario or --all, not both")
    from varact.sim.progress import RunProgress

    bars: list[RunProgress] = []

    def progress(total: int):
        bars.append(RunProgress(total, "compare --all"))
        return lambda run: bars[-1](run.ok)

    folder = output_folder(args.out, Path("varact-runs") / "library", args.force)
    try:
        with folder as staging:  # an exception discards the folder
            campaign = run_library(None, _names(args), duration=args.duration,
                                   workers=args.workers, scheduler=args.scheduler,
                                   progress=progress)
            written = write_summary(campaign, staging, figures=not args.no_figures)
    except ImportError as error:
        return fail(str(error))
    finally:
        for bar in bars:
            bar.close()
    out = folder.target
    print(summary_markdown(summary_frame(campaign)))
    for run in campaign.retried:
        state = "completed" if run.ok else "failed"
        print(f"varact: run {run.scenario} / {run.allocator} was started {run.attempts} times "
              f"(a worker process died) and {state}")
    for run in campaign.failures:
        print(f"varact: run {run.scenario} / {run.allocator} failed: {run.error}")
    print(f"wrote {len(written)} files to {out}")
    return 1 if campaign.failures else 0


@guarded
def run(args: argparse.Namespace) -> int:
    """Load, run each allocator, report, write."""
    if args.all:
        return _run_all(args)
    if not args.scenario:
        return fail("give a scenario, or --all for the whole library")
    if args.workers != 1 or args.scheduler:
        return fail("--workers and --scheduler apply to --all only")
    scenario = resolve_scenario(args.scenario)
    from varact import allocation

    names = _names(args) or scenario.compare
    for name in names:
        if name not in allocation.available():
            allocation.get(name)  # raises with the list of known names
    folder = output_folder(args.out, Path("varact-runs") / f"{scenario.name}-compare",
                           args.force)
    with folder as staging:
        results = [scenario.run(name, duration=args.duration) for name in names]
        runs = {result.allocator: result.metrics for result in results}
        print(f"{scenario.name}: {scenario.description}".rstrip(": "))
        print(metrics_table(runs))
        written = write_comparison(results, staging, figures=not args.no_figures)
    print(f"wrote {len(written)} files to {folder.target}")
    return 0
