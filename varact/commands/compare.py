"""``varact compare SCENARIO --allocators a,b``: the same scenario with several allocators."""

from __future__ import annotations

import argparse
from pathlib import Path

from varact.commands._common import guarded, resolve_scenario, write_comparison
from varact.sim import metrics_table


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    parser = subparsers.add_parser(
        "compare", help="run a scenario with several allocators, side by side",
        description="Run one scenario with each allocator and print one metrics table.")
    parser.add_argument("scenario", help="scenario file (or bundled scenario name)")
    parser.add_argument("--allocators", help="comma-separated names (default: the scenario's "
                        "[allocation] compare list)")
    parser.add_argument("--out", type=Path, help="output folder (default ./varact-runs/NAME)")
    parser.add_argument("--duration", type=float, help="override the duration [s]")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")


@guarded
def run(args: argparse.Namespace) -> int:
    """Load, run each allocator, report, write."""
    scenario = resolve_scenario(args.scenario)
    from varact import allocation

    names = [n.strip() for n in args.allocators.split(",") if n.strip()] \
        if args.allocators else scenario.compare
    for name in names:
        if name not in allocation.available():
            allocation.get(name)  # raises with the list of known names
    results = [scenario.run(name, duration=args.duration) for name in names]
    runs = {result.allocator: result.metrics for result in results}
    print(f"{scenario.name}: {scenario.description}".rstrip(": "))
    print(metrics_table(runs))
    out = args.out or Path("varact-runs") / f"{scenario.name}-compare"
    written = write_comparison(results, out, figures=not args.no_figures)
    print(f"wrote {len(written)} files to {out}")
    return 0
