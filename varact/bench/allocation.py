"""The allocator table of ``varact bench --full``: every allocator and backend on many shapes.

For each case (m task rows, n thrusters, nominal or with a lost thruster, optionally dead zones)
it times a full ``allocate()`` call on an already built problem and, separately, the build from a
guidance task stack plus the call, for every allocator and QP backend, next to same-run
baselines: ``qpsolvers.solve_qp(..., solver="osqp")`` on the same weighted QP,
``scipy.optimize.lsq_linear(method="bvls")`` on the same weighted least squares, and numpy's pinv
(recomputed by SVD each call, and precomputed). Median and 99th percentile in microseconds.

The problems cycle through a fixed set of targets (about 30 % of them saturating) so that warm
starts see realistic changes between calls. This is a benchmark, not a test: numbers depend on
the machine and its load.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from varact.bench.timing import time_calls

__all__ = ["DEFAULT_ALLOCATORS", "Case", "benchmark", "cases", "format_table"]

#: (allocator, options label, options) timed by default.
DEFAULT_ALLOCATORS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("pinv-zeta", {}),
    ("pinv-clip", {}),
    ("redistributed", {}),
    ("wls", {}),
    ("qp", {}),
    ("qp", {"path": "hard"}),
    ("hqp", {}),
)


class _GuidanceTask:
    """A duck-typed guidance task (what varact.guidance produces)."""

    def __init__(self, name: str, S: np.ndarray, target: np.ndarray, priority: int):
        self.name = name
        self.S = S
        self.target = target
        self.priority = priority
        self.weight = 1.0


@dataclass
class Case:
    """One benchmark case: dynamics, actuation and a cycle of task stacks."""

    label: str
    M: np.ndarray
    bias: np.ndarray
    A: np.ndarray
    efficiency: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    dead_zones: np.ndarray | None
    stacks: list[list[_GuidanceTask]]

    def problems(self) -> list[Any]:
        """Build the cycle of allocation problems (outside any timer)."""
        return [self.build(stack) for stack in self.stacks]

    def build(self, stack: list[_GuidanceTask]) -> Any:
        """Build one problem from a task stack (what the closed loop does every step).

        Like the closed loop, it reuses one :class:`~varact.allocation.ProblemBuilder` per
        vehicle: the constant limits are validated once, outside the timer.
        """
        builder = self.__dict__.get("_builder")
        if builder is None:
            from varact.allocation import ProblemBuilder

            builder = self.__dict__["_builder"] = ProblemBuilder(
                self.lower, self.upper, M_inv=self.M, dead_zones=self.dead_zones)
        return builder.build(stack, self.bias, self.A, None, self.efficiency)


def _geometry(n: int, rng: np.random.Generator) -> np.ndarray:
    if n == 3:  # the seed's crab
        return np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])
    angles = rng.uniform(-np.pi, np.pi, n)
    x = rng.uniform(-1, 1, n)
    y = rng.uniform(-1, 1, n)
    return np.vstack([np.cos(angles), np.sin(angles), x * np.sin(angles) - y * np.cos(angles)])


def cases(
    shapes: Sequence[tuple[int, int]] = ((3, 3), (3, 4), (3, 8), (6, 8)),
    *,
    lost: bool = True,
    dead_zone_n: Sequence[int] = (4,),
    n_targets: int = 40,
    seed: int = 0,
) -> list[Case]:
    """Return the benchmark cases: each shape nominal (and with thruster 0 lost)."""
    rng = np.random.default_rng(seed)
    out: list[Case] = []
    for m, n in shapes:
        geometry = _geometry(n, rng) if m == 3 else rng.normal(size=(m, n))
        variants = [("nominal", np.ones(n))]
        if lost:
            d = np.ones(n)
            d[0] = 0.0
            variants.append(("lost", d))
        for label, d in variants:
            out.append(_case(f"m={m} n={n} {label}", geometry, d, m, n, None, n_targets, rng))
        if n in dead_zone_n and m == 3:
            zones = np.full(n, 0.05)
            out.append(
                _case(f"m={m} n={n} dead zones", geometry, np.ones(n), m, n, zones, n_targets, rng)
            )
    return out


def _case(label, geometry, d, m, n, zones, n_targets, rng) -> Case:
    A = geometry * d
    limit = np.ones(n)
    # targets: mostly attainable, about 30 % beyond the limits
    reach = np.abs(A).sum(axis=1)
    stacks = []
    split = 2 if m == 3 else 3
    for k in range(n_targets):
        factor = 1.4 if k % 10 < 3 else 0.5
        goal = rng.uniform(-1, 1, m) * reach * factor / np.sqrt(n)
        S = np.eye(m)
        stacks.append(
            [
                _GuidanceTask("path", S[:split], goal[:split], 1),
                _GuidanceTask("orient", S[split:], goal[split:], 2),
            ]
        )
    return Case(label, np.eye(m), np.zeros(m), A, d, -limit, limit, zones, stacks)


def _baselines(case: Case, problems: list[Any], repeat: int) -> list[tuple[str, np.ndarray]]:
    import qpsolvers
    from scipy.optimize import lsq_linear

    from varact.allocation import get

    qp = get("qp")
    data = [qp.build(p) for p in problems]
    count = len(problems)
    rows = []

    def osqp(k: int) -> Any:
        d = data[k % count]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return qpsolvers.solve_qp(d.H, d.h, lb=d.lo, ub=d.hi, solver="osqp", verbose=False)

    from varact.allocation.backends import _quiet_c_stdout

    with _quiet_c_stdout():
        rows.append(("baseline qpsolvers.solve_qp osqp", time_calls(osqp, repeat)))
    ls = []
    for p in problems:
        factors = p.row_weights * 1e3 ** (len(p.levels) - 1.0 - p.row_levels)
        root = np.sqrt(factors)
        mu = np.sqrt(1e-3 * p.h_ref * p.e_x)
        A = np.vstack((p.Gs * root[:, None], np.diag(mu)))
        b = np.concatenate((p.target * root, mu * p.xp))
        ls.append((A, b, (p.lo_x, p.hi_x)))
    rows.append(
        (
            "baseline lsq_linear bvls",
            time_calls(
                lambda k: lsq_linear(*ls[k % count][:2], bounds=ls[k % count][2], method="bvls"),
                repeat,
            ),
        )
    )
    import daqp

    def bare_daqp(k: int) -> Any:
        d = data[k % count]
        return daqp.solve(d.H, d.h, d.C, d.hi, d.lo, np.zeros(d.h.size, dtype=np.int32))

    rows.append(("baseline daqp.solve (bare)", time_calls(bare_daqp, repeat)))
    mats = [(p.G, p.target) for p in problems]
    rows.append(
        (
            "baseline numpy pinv (SVD)",
            time_calls(lambda k: np.linalg.pinv(mats[k % count][0]) @ mats[k % count][1], repeat),
        )
    )
    pinvs = [np.linalg.pinv(G) for G, _ in mats]
    rows.append(
        (
            "baseline numpy pinv (precomputed)",
            time_calls(lambda k: pinvs[k % count] @ mats[k % count][1], repeat),
        )
    )
    return rows


def benchmark(
    allocators: Sequence[tuple[str, dict[str, Any]]] = DEFAULT_ALLOCATORS,
    solvers: Sequence[str] | None = None,
    repeat: int = 500,
    selected: Sequence[Case] | None = None,
    baselines: bool = True,
    with_build: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the benchmark and return one row per (allocator, backend, case, mode)."""
    from varact.allocation import available_backends, get

    solver_list = list(solvers) if solvers is not None else available_backends()
    rows: list[dict[str, Any]] = []
    for case in selected if selected is not None else cases():
        problems = case.problems()
        count = len(problems)
        for name, options in allocators:
            backends: list[str | None] = [None]
            if name in ("qp", "hqp"):
                backends = list(solver_list)
            for solver in backends:
                opts = dict(options)
                if solver is not None:
                    opts["solver"] = solver
                label = name + "".join(f" {k}={v}" for k, v in options.items())
                allocator = get(name, **opts)
                if progress:
                    progress(f"{case.label}: {label} {solver or ''}")
                statuses: dict[str, int] = {}

                def call(
                    k: int, allocator=allocator, statuses=statuses, problems=problems, count=count
                ) -> None:
                    status = allocator.allocate(problems[k % count]).status
                    statuses[status] = statuses.get(status, 0) + 1

                quiet = solver in ("osqp",)
                from varact.allocation.backends import _quiet_c_stdout

                context = _quiet_c_stdout() if quiet else _null()
                with context:
                    times = time_calls(call, repeat)
                    rows.append(_row(label, solver, case, "built", times, statuses))
                    if with_build:
                        stacks = case.stacks

                        def built_call(
                            k: int, allocator=allocator, case=case, stacks=stacks, count=count
                        ) -> None:
                            allocator.allocate(case.build(stacks[k % count]))

                        times = time_calls(built_call, repeat)
                        rows.append(_row(label, solver, case, "with build", times, None))
        if baselines:
            for label, times in _baselines(case, problems, repeat):
                rows.append(_row(label, None, case, "built", times, None))
    return rows


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _row(label, solver, case, mode, times, statuses) -> dict[str, Any]:
    return {
        "allocator": label,
        "solver": solver or "-",
        "case": case.label,
        "mode": mode,
        "median_us": float(np.median(times)),
        "p99_us": float(np.percentile(times, 99)),
        "status": ""
        if not statuses
        else ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
    }


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of the rows."""
    lines = [
        "| case | allocator | solver | mode | median us | p99 us | statuses |",
        "|---|---|---|---|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['allocator']} | {r['solver']} | {r['mode']} | "
            f"{r['median_us']:.1f} | {r['p99_us']:.1f} | {r['status']} |"
        )
    return "\n".join(lines)
