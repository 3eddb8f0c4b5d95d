"""What an allocator returns when its solver fails: never NaN, always within the limits.

The chain is: (1) box-constrained least squares on all task rows weighted by priority
(:func:`scipy.optimize.lsq_linear`, method ``"bvls"``), then (2) the previous command (zero
without one) clipped to the effective bounds. Dead zones are then enforced by
:func:`respect_dead_zones`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from varact.allocation.problem import AllocationProblem
from varact.dead_zone import inside_dead_zone

__all__ = ["fallback_forces", "respect_dead_zones"]

Array = NDArray[np.float64]


def respect_dead_zones(problem: AllocationProblem, forces: Array) -> Array:
    """Move every force inside its dead zone to the nearest admissible value.

    Admissible values are 0 and ``+-z_i``, when within the effective bounds; the nearest one is
    taken. Forces outside their dead zone are unchanged, and so is a force whose rate-limit
    window lies inside its dead zone (the rate limit wins: it produces no thrust this step).
    """
    z = problem.dead_zones
    f = np.array(forces, dtype=float)
    inside = inside_dead_zone(f, z)
    for i in np.flatnonzero(inside):
        lo, hi = problem.lo[i], problem.hi[i]
        candidates = [c for c in (0.0, z[i], -z[i]) if lo <= c <= hi]
        if candidates:
            f[i] = min(candidates, key=lambda c: abs(c - f[i]))
    return f


def fallback_forces(problem: AllocationProblem, gamma: float = 1e4) -> tuple[Array, str]:
    """Return forces from the fallback chain and the name of the step that produced them.

    Returns
    -------
    forces : ndarray, shape (n,)
        Finite forces within the effective bounds (N), dead zones respected.
    which : str
        ``"lsq_linear"`` or ``"previous_clipped"``.
    """
    try:
        from scipy.optimize import lsq_linear

        n_levels = len(problem.levels)
        factors = problem.row_weights * gamma ** (n_levels - 1 - problem.row_levels)
        root = np.sqrt(factors)
        mu = 1e-6 * problem.h_ref
        A = np.vstack((problem.Gs * root[:, None], np.sqrt(mu) * np.eye(problem.Gs.shape[1])))
        b = np.concatenate((problem.ts * root, np.sqrt(mu) * problem.xp))
        lo, hi = problem.lo_x, problem.hi_x
        if A.shape[1] == 0:
            raise ValueError("no free forces")
        equal = lo >= hi
        lo_b = np.where(equal, lo - 1e-12, lo)
        hi_b = np.where(equal, hi + 1e-12, hi)
        solution = lsq_linear(A, b, bounds=(lo_b, hi_b), method="bvls")
        x = np.clip(solution.x, lo, hi)
        if not np.isfinite(x).all():
            raise ValueError("non-finite least-squares solution")
        forces = problem.forces_from_scaled(x)
        which = "lsq_linear"
    except Exception:
        previous = problem.previous if problem.previous is not None else np.zeros(problem.n)
        forces = np.clip(previous, problem.lo, problem.hi)
        which = "previous_clipped"
    forces = np.clip(respect_dead_zones(problem, forces), problem.lo, problem.hi)
    return forces, which
