"""Stress campaign of the strict-priority allocator against an independent reference.

``python benchmarks/stress_allocation.py [--count 10000] [--seed 0] [--solvers daqp quadprog]``

Draws ``count`` hostile random problems (tests/allocation/stress.py: n = 2-8, asymmetric and
pinned bounds, dead zones, rate limits, L1 effort, efficiencies down to 0, 1-3 levels, force
scales 1e-3..1e5 N), solves each with ``hqp`` on every solver and compares with the
lexicographic reference (bvls, quadprog, dead-zone brute force). Prints, per solver, the counts
of level-1 gaps above 1e-6 and 1e-3 (relative to the task scale), false statuses, fallbacks,
inadmissible forces, and the quantiles of the level-1 gap.
"""

from __future__ import annotations

import argparse
import importlib.util
import pathlib
import sys
import time
from collections import Counter

import numpy as np

from varact import allocation as al

# the problems and the reference live with the tests (the property test uses them too); they
# are loaded by path so that the varact being measured is the one on PYTHONPATH
_STRESS = pathlib.Path(__file__).resolve().parents[1] / "tests" / "allocation" / "stress.py"
_spec = importlib.util.spec_from_file_location("varact_stress", _STRESS)
stress = sys.modules["varact_stress"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(stress)
judge, random_problem, reference = stress.judge, stress.random_problem, stress.reference


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solvers", nargs="+", default=["daqp", "quadprog"])
    parser.add_argument("--allocator", default="hqp")
    parser.add_argument("--show", type=int, default=0, help="print the first N bad seeds")
    args = parser.parse_args(argv)
    counts = {s: Counter() for s in args.solvers}
    gaps = {s: [] for s in args.solvers}
    bad = {s: [] for s in args.solvers}
    start = time.perf_counter()
    ref_failed = 0
    for i in range(args.count):
        seed = args.seed + i
        problem = random_problem(np.random.default_rng(seed))
        ref = reference(problem)
        ref_failed += ref.failed
        for solver in args.solvers:
            result = al.get(args.allocator, solver=solver).allocate(problem)
            verdict = judge(problem, result, ref)
            c = counts[solver]
            c[f"status {verdict.status}"] += 1
            c["inadmissible forces"] += verdict.inadmissible
            if verdict.reference_failed:
                continue
            g = float(verdict.gaps[0])
            gaps[solver].append(g)
            c["level-1 gap > 1e-6"] += g > 1e-6
            c["level-1 gap > 1e-3"] += g > 1e-3
            c["lower-level gap > 1e-6 (level 1 within 1e-6)"] += bool(
                g <= 1e-6 and (verdict.gaps[1:] > 1e-6).any())
            c["false task_infeasible"] += verdict.false_infeasible
            c["false optimal"] += verdict.false_optimal
            if g > 1e-6 or verdict.false_infeasible or verdict.false_optimal \
                    or verdict.inadmissible:
                bad[solver].append((seed, g, verdict.status, verdict.false_infeasible,
                                    verdict.false_optimal, verdict.inadmissible))
    elapsed = time.perf_counter() - start
    import varact

    print(f"varact from {pathlib.Path(varact.__file__).parent}")
    print(f"{args.count} problems (seeds {args.seed}..{args.seed + args.count - 1}), "
          f"allocator {args.allocator}, {elapsed:.0f} s; reference failed on {ref_failed}")
    for solver in args.solvers:
        print(f"\n[{solver}]")
        for key in sorted(counts[solver]):
            print(f"  {key:48s} {counts[solver][key]}")
        g = np.array(gaps[solver])
        qs = (0.5, 0.9, 0.99, 0.999, 1.0)
        print("  level-1 gap quantiles: " + ", ".join(
            f"q{q:g}={np.quantile(g, q):.2e}" for q in qs))
        for row in bad[solver][: args.show]:
            print("   bad seed", row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
