"""Accuracy and time of every QP backend on hostile random problems.

``python benchmarks/backend_accuracy.py [--count 500] [--seed 0]``

For each installed backend: ``qp`` (weighted) against the quadprog optimum of the same objective
(relative excess ``J / J_ref - 1``), and ``hqp`` against the lexicographic reference of
tests/allocation/stress.py (level-1 gap, false statuses); the wall time per allocation; how
many returned points the solution check rejected (and handed to quadprog), and fallbacks.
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
from varact.allocation.formulation import objective_value, priority_row_factors

_STRESS = pathlib.Path(__file__).resolve().parents[1] / "tests" / "allocation" / "stress.py"
_spec = importlib.util.spec_from_file_location("varact_stress", _STRESS)
stress = sys.modules["varact_stress"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(stress)


def quantiles(values, qs=(0.5, 0.99, 1.0), fmt="{:.1e}"):
    values = np.asarray(values, float)
    if not values.size:
        return "-"
    return " ".join(f"q{q:g}=" + fmt.format(np.quantile(values, q)) for q in qs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solvers", nargs="+", default=al.available_backends())
    args = parser.parse_args(argv)
    problems = [stress.random_problem(np.random.default_rng(args.seed + i))
                for i in range(args.count)]
    references = [stress.reference(p) for p in problems]
    exact_qp = al.get("qp", solver="quadprog")
    j_ref = []
    for p in problems:
        r = exact_qp.allocate(p)
        x = (r.forces / p.force_scale)[p.free]
        j_ref.append(objective_value(p, x, priority_row_factors(p, exact_qp.gamma),
                                     exact_qp.effort) if r.ok else np.nan)
    facts = {f.name: f for f in al.backends.backend_facts()}
    for solver in args.solvers:
        print(f"\n[{solver}] {facts[solver].describe() if solver in facts else ''}")
        for name in ("qp", "hqp"):
            allocator = al.get(name, solver=solver)
            counts = Counter()
            times, excess, gaps = [], [], []
            for p, ref, jr in zip(problems, references, j_ref, strict=True):
                start = time.perf_counter()
                result = allocator.allocate(p)
                times.append(time.perf_counter() - start)
                counts[result.status] += 1
                if name == "qp" and result.ok and np.isfinite(jr):
                    x = (result.forces / p.force_scale)[p.free]
                    j = objective_value(p, x, priority_row_factors(p, allocator.gamma),
                                        allocator.effort)
                    excess.append((j - jr) / max(abs(jr), 1e-300))
                if name == "hqp" and not ref.failed:
                    verdict = stress.judge(p, result, ref)
                    gaps.append(verdict.gaps[0])
                    counts["false status"] += verdict.false_infeasible or verdict.false_optimal
                    counts["level-1 gap > 1e-6"] += verdict.gaps[0] > 1e-6
                counts["inadmissible"] += stress.judge(p, result, ref).inadmissible
            rejected = sum(allocator.rejected.values())
            line = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            print(f"  {name:4s} {line}; points rejected {rejected}")
            ms = quantiles(np.array(times) * 1e3, fmt="{:.2f}")
            print(f"       time per allocation [ms] {ms}")
            if excess:
                print(f"       J / J_ref - 1: {quantiles(excess)}; "
                      f"> 1e-3: {int((np.array(excess) > 1e-3).sum())}")
            if gaps:
                print(f"       level-1 gap: {quantiles(gaps)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
