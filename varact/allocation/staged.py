"""Strict priorities by a sequence of QPs (used by ``hqp`` and by ``qp(path="hard")``).

Given the first ``n_hard`` priority levels as *hard* and a final objective:

1. Optimistic try: every hard level as an equality band, minimise the final objective. When it
   is feasible (the usual case: every hard task attainable) that is the answer, in one solve.
2. Otherwise, level by level: minimise the level's weighted residual (plus a tiny
   regularisation ``reg`` so the solution is unique) subject to the bands of the levels above;
   if the level is attained (residual within the band) its band is around its target, else
   around the value achieved (the level is reported *not attainable*); then minimise the final
   objective subject to every band.

Bands have half-width ``band`` in normalised row units (``|G_r x / |G_r| - t_r / |G_r|| <=
band``, ``x`` the scaled forces), the "tiny documented tolerance band". Rows with a negligible
norm (e.g. every force able to move them is lost) cannot be held: they are attained only if
their target is 0.
"""

from __future__ import annotations

from collections.abc import Callable
from time import perf_counter

import numpy as np
from numpy.typing import NDArray

from varact.allocation.backends import BackendSolution
from varact.allocation.formulation import QPData, build_qp
from varact.allocation.problem import AllocationProblem

__all__ = ["StagedOutcome", "solve_staged"]

Array = NDArray[np.float64]


class StagedOutcome:
    """Result of :func:`solve_staged`: ``x`` (None on failure) and the unattained levels."""

    __slots__ = ("failed", "infeasible_levels", "x")

    def __init__(self, x: Array | None, infeasible_levels: list[int], failed: bool = False):
        self.x = x
        self.infeasible_levels = infeasible_levels
        self.failed = failed


def solve_staged(
    problem: AllocationProblem,
    run: Callable[[QPData], BackendSolution],
    n_hard: int,
    final_factors: Array,
    effort: float,
    lo_x: Array,
    hi_x: Array,
    *,
    band: float = 1e-9,
    reg: float = 1e-8,
    timer: list[float] | None = None,
) -> StagedOutcome:
    """Solve with the first ``n_hard`` levels strictly above the final objective.

    Parameters
    ----------
    problem
        The problem.
    run
        Solves a :class:`QPData`, returning a :class:`BackendSolution` whose ``x`` is already
        mapped to the scaled forces.
    n_hard
        Number of leading priority levels held as equalities.
    final_factors
        Row factors of the final objective.
    effort
        Relative effort weight of the final objective.
    lo_x, hi_x
        Bounds on the scaled forces.
    band, reg
        Equality band half-width and the regularisation of the residual stages.
    timer
        A one-element list accumulating the build time (s).
    """
    t = problem.target
    held = problem.held
    stop = problem.level_rows[n_hard - 1].stop

    def build(*args, **kwargs) -> QPData:
        start = perf_counter()
        qp = build_qp(problem, *args, band=band, lo_x=lo_x, hi_x=hi_x, **kwargs)
        if timer is not None:
            timer[0] += perf_counter() - start
        return qp

    unheld = ~held[:stop]
    trivially_unattained = bool(unheld.any()) and bool((t[:stop][unheld] != 0).any())
    if not trivially_unattained:
        rows = np.flatnonzero(held[:stop])
        solution = run(build(final_factors, effort, hard_rows=rows, description="all levels"))
        if solution.ok:
            return StagedOutcome(solution.x, [])
        if solution.status == "failed":
            return StagedOutcome(None, [], failed=True)
    unattained: list[int] = []
    rows_so_far: list[NDArray[np.intp]] = []
    goals_so_far: list[Array] = []
    for j in range(n_hard):
        level = problem.level_rows[j]
        all_rows = np.arange(level.start, level.stop)
        rows = all_rows[held[all_rows]]
        if (t[all_rows[~held[all_rows]]] != 0).any():
            unattained.append(j)
        if not rows.size:
            continue
        factors = np.zeros(t.shape[0])
        factors[rows] = problem.row_weights[rows]
        hard = np.concatenate(rows_so_far) if rows_so_far else None
        goals = np.concatenate(goals_so_far) if goals_so_far else None
        solution = run(
            build(factors, reg, hard_rows=hard, hard_targets=goals, description=f"level {j}")
        )
        if not solution.ok:
            return StagedOutcome(None, unattained, failed=True)
        achieved = problem.Gn[rows] @ solution.x
        if np.abs(achieved - problem.tn[rows]).max() <= 10 * band:
            goals_so_far.append(problem.tn[rows])
        else:
            goals_so_far.append(achieved)
            if j not in unattained:
                unattained.append(j)
        rows_so_far.append(rows)
    hard = np.concatenate(rows_so_far) if rows_so_far else None
    goals = np.concatenate(goals_so_far) if goals_so_far else None
    solution = run(
        build(final_factors, effort, hard_rows=hard, hard_targets=goals, description="final")
    )
    if not solution.ok:
        return StagedOutcome(None, unattained, failed=True)
    return StagedOutcome(solution.x, sorted(unattained))
