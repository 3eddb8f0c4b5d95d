"""Strict priorities by a sequence of QPs (used by ``hqp`` and by ``qp(path="hard")``).

Given the first ``n_hard`` priority levels as *hard* and a final objective:

1. Optimistic try: every hard level as an equality band, minimise the final objective. When it
   is feasible (the usual case: every hard task attainable) that is the answer, in one solve.
   It is skipped when there are more hard rows than forces.
2. Otherwise, level by level: minimise the level's weighted residual subject to the bands of
   the levels above. This *residual stage* sees neither the effort weights nor the L1 effort
   (they would trade the level against effort): only the level's rows and a tiny uniform
   regularisation ``reg`` (relative to the level's own Hessian) that makes the solution unique.
   If the level is attained (every row within ``10 band``) its band is around its target; if
   not, a direct feasibility QP (the level's band at its target) decides, so that the
   regularisation cannot make an attainable level look unattainable; an unattainable level is
   held around the value achieved and reported *not attainable*. Then the final objective
   (effort, L1 effort) is minimised subject to every band.

Bands have half-width ``band`` in normalised row units, ``|G_r x / |G_r| - t_r / |G_r|| <=
band`` with ``x`` the scaled forces (default ``1e-8``: the "tiny documented tolerance band"; a
stage the solver wrongly calls infeasible is retried with wider bands, see ``_run_widening``).
Rows with a negligible norm (e.g. every force able to move them is lost, or round-off) cannot
be held: they are attained when their target is negligible too (within ``10 band`` of the
problem's task scale, not an exact ``!= 0`` test). Rows dependent on rows already held are not
held again (their band is implied), and once the held rows determine every force they are solved
exactly and the remaining stages are skipped.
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
        mapped to the scaled forces (and checked: a point outside the bounds or bands is
        returned as a failure).
    n_hard
        Number of leading priority levels held as equalities.
    final_factors
        Row factors of the final objective.
    effort
        Relative effort weight of the final objective.
    lo_x, hi_x
        Bounds on the scaled forces.
    band, reg
        Equality band half-width and the relative regularisation of the residual stages.
    timer
        A one-element list accumulating the build time (s).
    """
    held = problem.held
    stop = problem.level_rows[n_hard - 1].stop
    nx = problem.Gs.shape[1]
    attained_tol = 10 * band

    def timed(make: Callable[[], QPData]) -> QPData:
        start = perf_counter()
        qp = make()
        if timer is not None:
            timer[0] += perf_counter() - start
        return qp

    def final(hard, goals, width: float) -> QPData:
        return build_qp(problem, final_factors, effort, hard_rows=hard, hard_targets=goals,
                        band=width, lo_x=lo_x, hi_x=hi_x, description="final")

    negligible = _negligible_target(problem, attained_tol)
    unheld = ~held[:stop]
    trivially_unattained = bool((unheld & ~negligible[:stop]).any())
    rows = np.flatnonzero(held[:stop])
    # more equality rows than forces (e.g. a lost thruster): all levels at once is almost
    # surely infeasible, so go level by level directly (it still finds consistent targets)
    if not trivially_unattained and rows.size <= nx:
        solution = run(timed(lambda: final(rows, None, band)))
        if solution.ok:
            return StagedOutcome(solution.x, [])
        # infeasible, or a failed or rejected solve: go level by level
    unattained: list[int] = []
    basis: list[Array] = []
    rows_so_far: list[NDArray[np.intp]] = []
    goals_so_far: list[Array] = []
    x_last: Array | None = None
    for j in range(n_hard):
        level = problem.level_rows[j]
        all_rows = np.arange(level.start, level.stop)
        rows = all_rows[held[all_rows]]
        if (~negligible[all_rows[~held[all_rows]]]).any():
            unattained.append(j)
        if not rows.size:
            continue
        target = problem.tn[rows]
        if x_last is not None and len(basis) >= nx:
            # the levels above already determine every force: nothing is left to choose
            error = np.abs(problem.Gn[rows] @ x_last - target).max()
            if error > attained_tol and j not in unattained:
                unattained.append(j)
            continue
        hard = np.concatenate(rows_so_far) if rows_so_far else None
        goals = np.concatenate(goals_so_far) if goals_so_far else None
        solution = _run_widening(
            run, band,
            lambda width, hard=hard, goals=goals, rows=rows, j=j: timed(lambda: _residual_qp(
                problem, rows, reg, hard, goals, width, lo_x, hi_x, f"level {j}")),
            x_last,
        )
        if solution is None:
            return StagedOutcome(None, unattained, failed=True)
        x_last = solution.x
        achieved = problem.Gn[rows] @ solution.x
        attained = np.abs(achieved - target).max() <= attained_tol
        if not attained:
            # the regularised minimum can stay O(reg * condition) away from an attainable
            # target: ask directly whether the level's band at its target is feasible
            both = rows if hard is None else np.concatenate((hard, rows))
            wanted = target if goals is None else np.concatenate((goals, target))
            qp = timed(lambda both=both, wanted=wanted, j=j: _band_qp(
                problem, both, wanted, band, lo_x, hi_x, f"level {j} at its target"))
            direct = run(qp)
            second = getattr(run, "second_opinion", None)
            if not direct.ok and second is not None:
                # an active-set solver can call this degenerate, feasible QP infeasible
                direct = second(qp)
            if direct.ok and np.abs(problem.Gn[rows] @ direct.x - target).max() <= attained_tol:
                attained = True
                x_last = direct.x
        if not attained and reg > 0:
            # unattainable: the regularisation biases the achieved residual by O(reg) against
            # a residual that may itself be tiny; proximal steps (the regulariser centred on
            # the last point) remove that bias
            for _step in range(PROXIMAL_STEPS):
                qp = timed(lambda hard=hard, goals=goals, rows=rows, j=j: _residual_qp(
                    problem, rows, reg, hard, goals, band, lo_x, hi_x, f"level {j} proximal"))
                qp.h = qp.h - reg * x_last
                refined = run(qp)
                if not refined.ok:
                    break
                x_last = refined.x
            achieved = problem.Gn[rows] @ x_last
        if not attained and j not in unattained:
            unattained.append(j)
        # hold only rows independent of those already held: a dependent row's band is implied,
        # and dependent constraints defeat first-order and interior-point solvers
        keep = _independent(problem.Gn, rows, basis)
        rows_so_far.append(rows[keep])
        goals_so_far.append((target if attained else achieved)[keep])
        if len(basis) >= nx:
            # the held rows now determine every force: take the point where they all hit
            # their goals exactly (the band is a tolerance, not a target)
            x_last = _exact_point(problem, rows_so_far, goals_so_far, lo_x, hi_x, x_last)
    if x_last is not None and len(basis) >= nx:
        return StagedOutcome(x_last, sorted(unattained))
    hard = np.concatenate(rows_so_far) if rows_so_far else None
    goals = np.concatenate(goals_so_far) if goals_so_far else None
    solution = _run_widening(run, band, lambda width: timed(lambda: final(hard, goals, width)),
                             x_last)
    if solution is None:
        return StagedOutcome(None, unattained, failed=True)
    return StagedOutcome(solution.x, sorted(unattained))


#: Proximal refinements of an unattainable level's residual stage (see solve_staged).
PROXIMAL_STEPS = 2


def _negligible_target(problem: AllocationProblem, tol: float) -> NDArray[np.bool_]:
    """Rows whose target is negligible against the task scale (a round-off row's target).

    The scale of a row of level ``j`` is the largest row norm of the problem or the largest
    target of level ``j``, whichever is larger.
    """
    t = np.abs(problem.ts)
    top = float(np.sqrt(problem.row_norms_squared.max(initial=0.0)))
    scale = np.empty_like(t)
    for rows in problem.level_rows:
        scale[rows] = max(top, float(t[rows].max(initial=0.0)))
    return t <= tol * scale


def _bands(problem: AllocationProblem, hard, goals, width: float, nx: int):
    if hard is None or not len(hard):
        return np.zeros((0, nx)), np.zeros(0), np.zeros(0)
    return problem.Gn[hard], goals - width, goals + width


def _residual_qp(problem, rows, reg, hard, goals, width, lo_x, hi_x, description) -> QPData:
    """The residual stage: ``|W^1/2 (G x - t)|^2 / h_level + reg |x|^2`` on ``rows``, in bands.

    ``h_level`` is the mean diagonal of the level's Hessian: the regularisation is relative to
    the level itself and uniform (it ignores the effort weights, which may span 1 to 1e4).
    """
    Gs = problem.Gs[rows]
    Gw = Gs * problem.row_weights[rows][:, None]
    H = Gs.T @ Gw
    nx = H.shape[0]
    level = float(np.trace(H)) / nx
    inv = 1.0 / level if level > 0 else 1.0
    H *= inv
    H[np.diag_indices(nx)] += reg
    t = problem.ts[rows]
    h = -(Gw.T @ t) * inv
    C, cl, cu = _bands(problem, hard, goals, width, nx)
    offset = 0.5 * inv * float(problem.row_weights[rows] @ (t * t))
    return QPData(H, h, lo_x, hi_x, C, cl, cu, nx, description=description, offset=offset)


def _band_qp(problem, hard, goals, width, lo_x, hi_x, description) -> QPData:
    """The least-norm point within the bounds and the bands (a feasibility question)."""
    nx = problem.Gs.shape[1]
    C, cl, cu = _bands(problem, hard, goals, width, nx)
    return QPData(np.eye(nx), np.zeros(nx), lo_x, hi_x, C, cl, cu, nx, description=description)


def _exact_point(problem, rows_so_far, goals_so_far, lo_x, hi_x, x_near: Array) -> Array:
    """Solve the (square, independent) held rows exactly; ``x_near`` if that leaves the box."""
    C = problem.Gn[np.concatenate(rows_so_far)]
    goals = np.concatenate(goals_so_far)
    x = np.linalg.lstsq(C, goals, rcond=None)[0]
    slack = 1e-9 * (1.0 + np.maximum(np.abs(lo_x), np.abs(hi_x)))
    if not np.isfinite(x).all() or (x < lo_x - slack).any() or (x > hi_x + slack).any():
        return x_near
    return np.minimum(np.maximum(x, lo_x), hi_x)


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


def _run_widening(run, band: float, make: Callable[[float], QPData],
                  x_known: Array | None = None) -> BackendSolution | None:
    """Run a stage whose bands are feasible by construction; ``make(width)`` builds it.

    If the solver disagrees (round-off on a thin band, or a degenerate stage whose known
    feasible point sits on the edge of a band), ask the allocator's second opinion (quadprog)
    on the same QP, then retry with a band 10, then 100 times wider. If every try fails,
    ``x_known`` (a point the previous stage found, feasible for every band held) is returned:
    the levels above keep what they achieved and only this stage's objective is not improved.
    """
    qp = make(band)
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
    for factor in (10.0, 100.0):
        solution = run(make(factor * band))
        if solution.ok:
            return solution
    if x_known is not None:
        return BackendSolution(x_known, "optimal")
    return None
