"""A primal active-set solver for the box-constrained QP ``min 0.5 x'Hx + h'x, lo <= x <= hi``.

``H`` must be positive definite. The working set marks each variable free (0), at its lower
bound (-1) or at its upper bound (+1); from a feasible point the solver repeatedly minimises over
the free variables, steps back to the first bound it crosses (adding it), and when the subspace
minimiser is feasible releases the bound with the most negative multiplier, until every
multiplier is >= 0. This is exact (finite termination) and warm-starts well: passing the previous
working set usually ends in one or two iterations. It is the method of Haerkegaard's WLS control
allocation, written for the Hessian form.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["solve_box_qp"]

Array = NDArray[np.float64]


def solve_box_qp(
    H: Array,
    h: Array,
    lo: Array,
    hi: Array,
    working_set: NDArray[np.int8] | None = None,
    *,
    max_iter: int | None = None,
    tol: float = 1e-12,
) -> tuple[Array | None, NDArray[np.int8], int]:
    """Solve the box QP.

    Parameters
    ----------
    H, h
        Hessian (positive definite) and linear term.
    lo, hi
        Bounds (``-inf`` / ``inf`` allowed), ``lo <= hi``.
    working_set
        Warm start: -1 / 0 / +1 per variable (ignored if the shape differs).
    max_iter
        Iteration limit, default ``10 n + 20``.
    tol
        Multiplier and feasibility tolerance (the problem is expected to be scaled to O(1)).

    Returns
    -------
    x : ndarray or None
        The minimiser (None if the iteration limit was reached).
    working_set : ndarray of int8
        The final working set (for the next warm start).
    iterations : int
    """
    n = h.shape[0]
    if working_set is not None and working_set.shape == (n,):
        W = working_set.astype(np.int8, copy=True)
    else:
        W = np.zeros(n, dtype=np.int8)
    W[(W == -1) & ~np.isfinite(lo)] = 0
    W[(W == 1) & ~np.isfinite(hi)] = 0
    pinned = lo >= hi
    W[pinned] = -1
    x = np.where(W == -1, lo, np.where(W == 1, hi, np.clip(0.0, lo, hi)))
    limit = 10 * n + 20 if max_iter is None else max_iter
    for iteration in range(1, limit + 1):
        free = W == 0
        target = x.copy()
        if free.any():
            bound = ~free
            rhs = -h[free]
            if bound.any():
                rhs -= H[np.ix_(free, bound)] @ x[bound]
            target[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        step = target - x
        below = free & (target < lo - tol)
        above = free & (target > hi + tol)
        if below.any() or above.any():
            ratios = np.full(n, np.inf)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratios[below] = (lo[below] - x[below]) / step[below]
                ratios[above] = (hi[above] - x[above]) / step[above]
            j = int(np.argmin(ratios))
            alpha = max(0.0, min(1.0, float(ratios[j])))
            x = x + alpha * step
            if below[j]:
                x[j] = lo[j]
                W[j] = -1
            else:
                x[j] = hi[j]
                W[j] = 1
            x = np.minimum(np.maximum(x, lo), hi)
            continue
        x = np.minimum(np.maximum(target, lo), hi)
        gradient = H @ x + h
        multipliers = np.where(W == -1, gradient, np.where(W == 1, -gradient, 0.0))
        multipliers[pinned] = 0.0
        j = int(np.argmin(multipliers))
        if multipliers[j] >= -tol:
            return x, W, iteration
        W[j] = 0
    return None, W, limit
