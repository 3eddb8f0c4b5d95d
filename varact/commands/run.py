"""``varact run SCENARIO``: run one scenario, print its metrics, write its outputs.

Exit status: 0 the path was followed; 1 the run diverged (unless the scenario expects it);
2 bad input; 3 the path was not followed for part of the run: the guidance was in mode
``"none"`` (nothing could be steered, the vehicle only slowed down and held its heading).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from varact.commands._common import guarded, resolve_scenario, write_run
from varact.commands._output import output_folder
from varact.sim import metrics_table


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-command."""
    parser = subparsers.add_parser(
        "run", help="run a scenario file and write metrics, time series and figures",
        description="Run one scenario (a TOML file, or the name of a bundled scenario).")
    parser.add_argument("scenario", help="scenario file (or bundled scenario name)")
    parser.add_argument("--allocator", help="allocator to use instead of the scenario's")
    parser.add_argument("--out", type=Path, help="output folder, new or empty (default "
                        "./varact-runs/NAME, replaced on each run); checked before the run")
    parser.add_argument("--force", action="store_true",
                        help="replace a non-empty --out folder (atomically, once the run's "
                        "files are all written)")
    parser.add_argument("--duration", type=float, help="override the duration [s]")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--animate", action="store_true", help="also write animation.gif")


@guarded
def run(args: argparse.Namespace) -> int:
    """Load, check the output folder, run, report, write (the folder appears complete)."""
    scenario = resolve_scenario(args.scenario)
    from varact import allocation

    if args.allocator is not None and args.allocator not in allocation.available():
        allocation.get(args.allocator)  # raises with the list of known names
    folder = output_folder(args.out, Path("varact-runs") / f"{scenario.name}-"
                           f"{args.allocator or scenario.allocator}", args.force)
    with folder as staging:
        result = scenario.run(args.allocator, duration=args.duration)
        print(f"{scenario.name}: {scenario.description}".rstrip(": "))
        print(metrics_table({result.allocator: result.metrics}))
        for event in result.events:
            kind = result.event_kind_label(event)
            print(f"  t = {event.time:8.2f} s  {kind:13s} {event.description}")
        written = write_run(result, staging, figures=not args.no_figures,
                            animation=args.animate)
    print(f"wrote {len(written)} files to {folder.target}")
    if result.metrics.get("diverged") and not scenario.expect.get("may_diverge"):
        return 1
    laws = result.timeseries["law"] if "law" in result.timeseries else ()
    if any(law == "none" for law in laws):
        print("the path was not followed: the guidance found nothing it could steer "
              "(mode 'none'); exit status 3")
        return NOT_FOLLOWED
    return 0


#: exit status when the guidance was in mode "none" for part of the run
NOT_FOLLOWED = 3
