"""``varact demo``: the main job, with no arguments.

crab3 (three thrusters, limits +-0.5 N) follows a circle of radius 5 m at 1.5 m/s while
holding its heading at 45 deg. At t = 20 s thruster T1 drops to half its efficiency: the
weakened vehicle can no longer hold the path and the heading together within its limits.
The source report's pseudo-inverse (pinv-zeta, no limits), the same with clipped commands
(pinv-clip), the weighted QP (qp) and the strict-priority QP (hqp) fly the same run. The
headline (after the fault: largest cross-track error, largest heading error, commands
beyond the limits) is printed; the full metrics table, the time series and the figures,
among them comparison.png, are written to the output folder (default ./varact-demo/).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from varact.commands._common import (
    add_allocators_argument,
    check_duration,
    fail,
    guarded,
    write_comparison,
)
from varact.sim.columns import command_column

DEMO_ALLOCATORS = ("pinv-zeta", "pinv-clip", "qp", "hqp")
#: the story's numbers
F_MAX = 0.5  # N, thrust limit of every thruster
RADIUS = 5.0  # m
SPEED = 1.5  # m/s
HEADING = math.pi / 4  # rad, held by the orientation task
FAULT_TIME = 20.0  # s
EFFICIENCY_AFTER = 0.5  # T1's efficiency after the fault
DURATION = 45.0  # s
CONTROL_RATE = 50.0  # Hz, as the library's crab3 scenarios
LABEL = "demo: crab3 on a 5 m circle, T1 weakens to 50 % at 20 s"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-command."""
    parser = subparsers.add_parser(
        "demo", help="crab3 loses half of a thruster on a circle: allocators compared",
        description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("varact-demo"),
                        help="output folder (default ./varact-demo)")
    parser.add_argument("--duration", type=float, default=DURATION,
                        help=f"simulated time [s], more than the fault time {FAULT_TIME:g} s "
                             f"(default {DURATION:g})")
    add_allocators_argument(parser, default=DEMO_ALLOCATORS)
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")


def demo_vehicle():
    """crab3 with limits +-F_MAX whose T1 drops to EFFICIENCY_AFTER at FAULT_TIME."""
    from varact.plant import StepEfficiency, crab3

    return crab3(f_max=F_MAX).with_efficiency(
        {0: StepEfficiency(time=FAULT_TIME, value=EFFICIENCY_AFTER)})


def demo_results(duration: float = DURATION, allocators: Sequence[str] = DEMO_ALLOCATORS):
    """Run the demo scenario with each allocator; return the results (same order)."""
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.sim import simulate

    vehicle = demo_vehicle()
    results = []
    for name in allocators:
        follower = PathFollower(Circle((0.0, 0.0), RADIUS), vehicle.dynamics, speed=SPEED,
                                orientation=FixedHeading(HEADING))
        results.append(simulate(vehicle, None, follower, name, initial_state=[
            -4.0, -RADIUS - 2.0, 0.0, 0.5, 0.0, 0.0], duration=duration,
            control_rate=CONTROL_RATE, label=LABEL))
    return results


def after_fault(result, fault_time: float = FAULT_TIME) -> dict[str, float]:
    """What the headline reports of one run, over ``t > fault_time``.

    Returns
    -------
    dict
        ``y1_max`` [m] largest |cross-track error|, ``heading_error_max`` [rad] largest
        |orientation error|, ``limit_violations`` [-] number of (step, thruster) commands
        beyond the thrust limits.
    """
    frame = result.timeseries
    later = frame[frame["t"] > fault_time]
    vehicle = result.vehicle
    commands = np.column_stack([later[command_column(i)].to_numpy(dtype=float)
                                for i in range(vehicle.n_thrusters)])
    tolerance = 1e-9 * np.maximum(1.0, np.abs(vehicle.upper))
    beyond = (commands > vehicle.upper + tolerance) | (commands < vehicle.lower - tolerance)
    orientation = np.abs(later["orientation_error"].to_numpy(dtype=float))
    return {
        "y1_max": float(np.nanmax(np.abs(later["y1"].to_numpy(dtype=float)))),
        "heading_error_max": float(np.nanmax(orientation)) if orientation.size else math.nan,
        "limit_violations": int(beyond.sum()),
    }


def headline(results) -> list[str]:
    """The few lines ``varact demo`` prints: the story and one line per allocator."""
    lines = [
        f"varact demo: crab3 (limits ±{F_MAX:g} N) follows a {RADIUS:g} m circle at "
        f"{SPEED:g} m/s holding a {math.degrees(HEADING):g}° heading;",
        f"at t = {FAULT_TIME:g} s thruster T1 drops to {EFFICIENCY_AFTER:.0%}: path and "
        "heading can no longer both be held.",
        f"after the fault  {'max |y1| [mm]':>14s}  {'max heading error [rad]':>23s}  "
        "commands beyond the limits",
    ]
    for result in results:
        numbers = after_fault(result)
        lines.append(f"  {result.allocator:14s} {1e3 * numbers['y1_max']:14.2f}  "
                     f"{numbers['heading_error_max']:23.2f}  "
                     f"{numbers['limit_violations']:>10d}")
    return lines


#: the figures the demo writes, in this order (the comparison holds the forces)
DEMO_FIGURES = ("comparison", "trajectory", "tracking", "efficiencies", "allocation_times")


def write_demo_figures(results, out: Path) -> list[Path]:
    """Write :data:`DEMO_FIGURES` as PNG files into ``out``; return the paths."""
    from varact.viz import (
        plot_allocation_times,
        plot_comparison,
        plot_efficiencies,
        plot_tracking,
        plot_trajectory,
        save_figure,
    )

    makers = {
        "comparison": lambda: plot_comparison(results),
        "trajectory": lambda: plot_trajectory(results),
        "tracking": lambda: plot_tracking(results),
        "efficiencies": lambda: plot_efficiencies(results[0]),
        "allocation_times": lambda: plot_allocation_times(results),
    }
    return [save_figure(makers[name](), out / f"{name}.png") for name in DEMO_FIGURES]


@guarded
def run(args: argparse.Namespace) -> int:
    """Run, print the headline, write the files."""
    from varact import allocation

    duration = check_duration(args.duration)
    if duration <= FAULT_TIME:
        return fail(f"--duration: expected more than the fault time {FAULT_TIME:g} s (the "
                    f"demo is about what happens after it), found {duration:g}")
    names = list(args.allocators)
    for name in names:
        allocation.get(name)  # unknown names: an error with suggestions, before any run
    results = demo_results(duration, names)
    for line in headline(results):
        print(line)
    written = write_comparison(results, args.out, figures=False)
    if not args.no_figures:
        written += write_demo_figures(results, args.out)
    figures = [path.name for path in written if path.suffix == ".png"]
    print(f"full table: {args.out / 'metrics.md'}; figures: {', '.join(figures) or 'none'}")
    return 0
