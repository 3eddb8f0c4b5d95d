"""``redistributed``: redistributed pseudo-inverse (sequential desaturation), the mixer baseline.

The weighted pseudo-inverse of all task rows (rows weighted by ``weight * gamma^(L-1-level)``,
forces scaled by the force scale, so "minimum norm" means minimum relative effort) is computed
on the free forces; every force beyond its bound is fixed at that bound and the rest re-solved
for what remains, until no free force violates a bound or none is left (at most ``n`` rounds).
Lost forces are held at zero. A force left inside its dead zone is moved to the nearest
admissible value. This is what PX4-style mixers do: cheap, within the limits, but not optimal.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from varact._validation import as_finite_float
from varact.allocation.base import Allocator
from varact.allocation.fallback import respect_dead_zones
from varact.allocation.formulation import priority_row_factors
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult
from varact.errors import ValidationError

__all__ = ["Redistributed"]


class Redistributed(Allocator):
    """Redistributed pseudo-inverse.

    Parameters
    ----------
    gamma
        Weight ratio between consecutive priority levels (>= 1).
    """

    name = "redistributed"

    def __init__(self, *, gamma: float = 1e4) -> None:
        super().__init__()
        value = as_finite_float("gamma", gamma)
        if value < 1:
            raise ValidationError("gamma", "a weight ratio >= 1", gamma)
        self.gamma = value

    def solve(self, problem: AllocationProblem) -> AllocationResult:  # noqa: D102
        start = perf_counter()
        root = np.sqrt(priority_row_factors(problem, self.gamma))
        A = problem.Gs * root[:, None]
        b = problem.ts * root
        lo, hi = problem.lo_x, problem.hi_x
        nx = A.shape[1]
        x = np.zeros(nx)
        free = np.ones(nx, dtype=bool)
        rounds = 0
        while free.any() and rounds <= nx:
            rounds += 1
            rhs = b - A[:, ~free] @ x[~free]
            x[free] = np.linalg.pinv(A[:, free]) @ rhs
            over = free & (x > hi)
            under = free & (x < lo)
            if not (over.any() or under.any()):
                break
            x[over] = hi[over]
            x[under] = lo[under]
            free &= ~(over | under)
        x = np.minimum(np.maximum(x, lo), hi)
        forces = problem.forces_from_scaled(x)
        if problem.dead_zones.any():
            forces = respect_dead_zones(problem, forces)
        return AllocationResult(
            forces,
            problem,
            allocator=self.name,
            solve_time=perf_counter() - start,
            info={"rounds": rounds},
        )
