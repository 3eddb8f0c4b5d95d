"""``varact degrade``: the degradation curve, attained over demanded path acceleration against d.

``varact degrade`` prints, for each vehicle of :data:`varact.sim.degradation.CASES`, the
fraction of the path task each allocator delivers as the thrusters weaken (uniformly, or one
thruster with ``--thruster``), next to the best attainable within the bounds, and with
``--figure FILE`` writes the figure (PNG).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from varact.commands._common import fail, guarded

DEFAULT_ALLOCATORS = "qp,wls,hqp,redistributed,pinv-clip"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``degrade`` sub-command."""
    parser = subparsers.add_parser(
        "degrade", help="the degradation curve: path task delivered against efficiency d",
        description="For each vehicle, ask for a path acceleration (and an orientation one) "
                    "while the efficiency d falls from 1 to 0, and print the attained fraction "
                    "of the path task per allocator next to the best attainable within the "
                    "force bounds.")
    parser.add_argument("--cases", default=None,
                        help="comma-separated vehicles (default: crab3, twin-propeller, "
                             "seed-auv, supply-vessel)")
    parser.add_argument("--allocators", default=DEFAULT_ALLOCATORS,
                        help=f"comma-separated allocator names (default: {DEFAULT_ALLOCATORS})")
    parser.add_argument("--thruster", type=int, default=None,
                        help="weaken only this thruster (index from 0); default: all uniformly")
    parser.add_argument("--steps", type=int, default=21,
                        help="number of d values from 1 to 0 (default 21)")
    parser.add_argument("--no-orientation", action="store_true",
                        help="leave out the priority-2 orientation task")
    parser.add_argument("--figure", type=Path, help="write the figure to this PNG file")
    parser.add_argument("--csv", type=Path, help="write the curve to this CSV file")


def _split(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


@guarded
def run(args: argparse.Namespace) -> int:
    """Compute, print and optionally draw the degradation curves."""
    import pandas as pd

    from varact import allocation
    from varact.sim.degradation import CASES, degradation_curve

    cases = list(CASES) if args.cases is None else _split(args.cases)
    unknown = [name for name in cases if name not in CASES]
    if unknown or not cases:
        return fail(f"unknown case(s) {unknown}; choose from {sorted(CASES)}")
    names = _split(args.allocators)
    missing = [name for name in names if name not in allocation.available()]
    if missing or not names:
        return fail(f"unknown allocator(s) {missing}; see `varact list allocators`")
    if args.steps < 2:
        return fail(f"--steps must be at least 2, got {args.steps}")
    levels = np.linspace(1.0, 0.0, args.steps)
    curves = {}
    for name in cases:
        pattern = "uniform" if args.thruster is None else args.thruster
        n = CASES[name].vehicle.n_thrusters
        if args.thruster is not None and not 0 <= args.thruster < n:
            return fail(f"--thruster {args.thruster}: {name} has thrusters 0..{n - 1}")
        curves[name] = degradation_curve(name, names, levels, pattern,
                                         orientation=not args.no_orientation)
    for name, frame in curves.items():
        table = frame.pivot(index="d", columns="allocator", values="attained")[names]
        table["attainable"] = frame.groupby("d")["attainable"].first()
        print(f"\n{name}: attained / demanded path acceleration")
        print(table.sort_index(ascending=False).to_string(float_format=lambda v: f"{v:.4f}"))
    if args.csv is not None:
        joined = pd.concat([frame.assign(case=name) for name, frame in curves.items()])
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        joined.to_csv(args.csv, index=False)
        print(f"\nwrote {args.csv}")
    if args.figure is not None:
        from varact.viz.degradation import plot_degradation
        from varact.viz.save import save_figure

        args.figure.parent.mkdir(parents=True, exist_ok=True)
        save_figure(plot_degradation(curves), args.figure)
        print(f"wrote {args.figure}")
    return 0
