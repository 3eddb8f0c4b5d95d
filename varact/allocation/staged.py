"""Strict priorities by a sequence of QPs (used by ``hqp`` and by ``qp(path="hard")``).

Given the first ``n_hard`` priority levels as *hard* and a final objective:

1. Optimistic try: every hard level as an equality band, minimise the final objective. When it
   is feasible (the usual case: every hard task attainable) that is the answer, in one solve.
   It is skipped when there are more hard rows than forces.
2. Otherwise, level by level: minimise the level's weighted residual (plus a tiny
   regularisation ``reg`` so the solution is unique) subject to the bands of the levels above;
   if the level is attained (residual within the band) its band is around its target, else
   around the value achieved (the level is reported *not attainable*); then minimise the final
   objective subject to every band.

Bands have half-width ``band`` in normalised row units, ``|G_r x / |G_r| - t_r / |G_r|| <=
band`` with ``x`` the scaled forces (default ``1e-8``: the "tiny documented tolerance band"; a
stage the solver wrongly calls infeasible is retried with wider bands, see ``_run_widening``).
Rows with a negligible norm (e.g. every force able to move them is lost) cannot be held: they
are attained only if their target is 0. Rows dependent on rows already held are not held again
(their band is implied), and once the held rows determine every force the remaining stages are
skipped.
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
    band: float = 1e-8,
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

    def build(*args, band_override: float | None = None, **kwargs) -> QPData:
        start = perf_counter()
        width = band if band_override is None else band_override
        qp = build_qp(problem, *args, band=width, lo_x=lo_x, hi_x=hi_x, **kwargs)
        if timer is not None:
            timer[0] += perf_counter() - start
        return qp

    unheld = ~held[:stop]
    trivially_unattained = bool(unheld.any()) and bool((t[:stop][unheld] != 0).any())
    rows = np.flatnonzero(held[:stop])
    # more equality rows than forces (e.g. a lost thruster): all levels at once is almost
    # surely infeasible, so go level by level directly (it still finds consistent targets)
    if not trivially_unattained and rows.size <= problem.Gs.shape[1]:
        solution = run(build(final_factors, effort, hard_rows=rows, description="all levels"))
        if solution.ok:
            return StagedOutcome(solution.x, [])
        # infeasible, or a failed solve (interior-point solvers may fail on a thin band
        # instead of saying infeasible): go level by level
    unattained: list[int] = []
    basis: list[Array] = []
    rows_so_far: list[NDArray[np.intp]] = []
    goals_so_far: list[Array] = []
    nx = problem.Gs.shape[1]
    x_last: Array | None = None
    for j in range(n_hard):
        level = problem.level_rows[j]
        all_rows = np.arange(level.start, level.stop)
        rows = all_rows[held[all_rows]]
        if (t[all_rows[~held[all_rows]]] != 0).any():
            unattained.append(j)
        if not rows.size:
            continue
        if x_last is not None and len(basis) >= nx:
            # the levels above already determine every force: nothing is left to choose
            error = np.abs(problem.Gn[rows] @ x_last - problem.tn[rows]).max()
            if error > 10 * band and j not in unattained:
                unattained.append(j)
            continue
        factors = np.zeros(t.shape[0])
        factors[rows] = problem.row_weights[rows]
        hard = np.concatenate(rows_so_far) if rows_so_far else None
        goals = np.concatenate(goals_so_far) if goals_so_far else None
        solution = _run_widening(
            run,
            build,
            band,
            factors,
            reg,
            hard_rows=hard,
            hard_targets=goals,
            description=f"level {j}",
        )
        if solution is None:
            return StagedOutcome(None, unattained, failed=True)
        x_last = solution.x
        achieved = problem.Gn[rows] @ solution.x
        attained = np.abs(achieved - problem.tn[rows]).max() <= 10 * band
        if not attained and j not in unattained:
            unattained.append(j)
        # hold only rows independent of those already held: a dependent row's band is implied,
        # and dependent constraints defeat first-order and interior-point solvers
        keep = _independent(problem.Gn, rows, basis)
        rows_so_far.append(rows[keep])
        goals_so_far.append((problem.tn[rows] if attained else achieved)[keep])
    if x_last is not None and len(basis) >= nx:
        return StagedOutcome(x_last, sorted(unattained))
    hard = np.concatenate(rows_so_far) if rows_so_far else None
    goals = np.concatenate(goals_so_far) if goals_so_far else None
    solution = _run_widening(
        run,
        build,
        band,
        final_factors,
        effort,
        hard_rows=hard,
        hard_targets=goals,
        description="final",
    )
    if solution is None:
        return StagedOutcome(None, unattained, failed=True)
    return StagedOutcome(solution.x, sorted(unattained))


def _independent(Gn: Array, rows: NDArray[np.intp], basis: list[Array]) -> NDArray[np.bool_]:
    """Mark the rows of ``Gn`` that are independent of ``basis`` (updated in place)."""
    keep = np.zeros(rows.size, dtype=bool)
    for k, r in enumerate(rows):
        v = Gn[r].copy()
        for b in basis:
            v -= (b @ v) * b
        norm = float(np.sqrt(v @ v))
        if norm > 1e-9:
            basis.append(v / norm)
            keep[k] = True
    return keep


def _run_widening(run, build, band, *args, **kwargs) -> BackendSolution | None:
    """Run a stage whose bands are feasible by construction.

    If the solver disagrees (round-off on a thin band), retry with a band 1e2, then 1e4 times
    wider (first-order and interior-point solvers need it more often than the active-set ones).
    """
    qp = build(*args, **kwargs)
    solution = run(qp)
    if solution.ok:
        return solution
    # an active-set solver can call a degenerate feasible stage (more active constraints than
    # variables) infeasible: ask the allocator's second opinion (quadprog) on the same QP
    second = getattr(run, "second_opinion", None)
    if second is not None:
        solution = second(qp)
        if solution.ok:
            return solution
    for factor in (1e2, 1e4):
        solution = run(build(*args, band_override=factor * band, **kwargs))
        if solution.ok:
            return solution
    return None
