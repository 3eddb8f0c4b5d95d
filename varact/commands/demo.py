"""``varact demo``: the main job, with no arguments.

crab3 (thrust limits +-0.5 N, rate limit 20 N/s) follows a circle of radius 10 m holding a
fixed heading; thruster T1 is lost at t = 20 s. The source report's pseudo-inverse
(``pinv-zeta``, no limits) is compared with the weighted QP, the strict-priority QP and
weighted least squares on the same run; the table is printed and the figures written to
``./varact-demo/``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from varact.commands._common import write_comparison

DEMO_ALLOCATORS = ("pinv-zeta", "qp", "hqp", "wls")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-command."""
    parser = subparsers.add_parser(
        "demo", help="crab3 loses a thruster on a circle: allocators compared",
        description=__doc__.splitlines()[2] if __doc__ else None)
    parser.add_argument("--out", type=Path, default=Path("varact-demo"),
                        help="output folder (default ./varact-demo)")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s]")


def demo_results(duration: float = 60.0):
    """Run the demo scenario with every demo allocator; return the results."""
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import StepEfficiency, crab3
    from varact.sim import simulate

    vehicle = crab3(f_max=0.5).with_efficiency({0: StepEfficiency(time=20.0, value=0.0)})
    results = []
    for name in DEMO_ALLOCATORS:
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                                orientation=FixedHeading(math.pi / 4))
        results.append(simulate(vehicle, None, follower, name, initial_state=[
            -4.0, -12.0, 0.0, 0.5, 0.0, 0.0], duration=duration, label="demo: crab3 loses T1"))
    return results


def run(args: argparse.Namespace) -> int:
    """Run, print, write."""
    from varact.sim import metrics_table

    results = demo_results(args.duration)
    print("varact demo: crab3 (limits +-0.5 N) on a circle of radius 10 m, heading held at "
          "45 deg; thruster T1 is lost at t = 20 s. pinv-zeta is the source report's "
          "reference (no limits: its commands beyond +-0.5 N are counted as violations).\n")
    print(metrics_table({result.allocator: result.metrics for result in results}))
    for event in results[0].events:
        print(f"  t = {event.time:6.2f} s  {event.kind:12s} {event.description}")
    written = write_comparison(results, args.out)
    print(f"\nwrote {len(written)} files to {args.out}/")
    return 0
