"""``wls``: weighted least squares with box limits, by an exact active-set method.

The objective is the weighted one of ``qp`` (priorities as weights ``gamma^(L-1-j)``, relative
effort, L1 effort by splitting, see :mod:`varact.allocation.formulation`); the only constraints
are the effective bounds, so the solver is :func:`~varact.allocation.active_set.solve_box_qp`,
warm-started from the previous call's active set when the problem has the same shape. No QP
library is involved.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from varact._validation import as_finite_float
from varact.allocation.active_set import solve_box_qp
from varact.allocation.constrained import ConstrainedAllocator, ConvexSolution, SolveFailed, snap
from varact.allocation.formulation import (
    QPData,
    build_qp,
    objective_value,
    priority_row_factors,
)
from varact.allocation.problem import AllocationProblem
from varact.errors import ValidationError

__all__ = ["WeightedLeastSquares"]


class WeightedLeastSquares(ConstrainedAllocator):
    """Box-constrained weighted least squares (``wls``).

    Parameters
    ----------
    gamma
        Weight ratio between consecutive priority levels (>= 1).
    effort
        Effort weight relative to the priority-1 block, > 0 (the effort prices commanded force
        and pulls a reachable priority-1 task off by about ``effort`` relative, see
        :mod:`varact.allocation.formulation`; default 1e-8).
    dead_zones, max_nodes
        See :class:`~varact.allocation.constrained.ConstrainedAllocator`.
    warm_start
        Start from the previous active set.
    """

    name = "wls"
    solver_name = "active-set"

    def __init__(
        self,
        *,
        gamma: float = 1e3,
        effort: float = 1e-8,
        dead_zones: str = "exact",
        max_nodes: int = 256,
        warm_start: bool = True,
    ) -> None:
        super().__init__(effort=effort, dead_zones=dead_zones, max_nodes=max_nodes)
        value = as_finite_float("gamma", gamma)
        if value < 1:
            raise ValidationError("gamma", "a weight ratio >= 1", gamma)
        self.gamma = value
        self.warm_start = bool(warm_start)
        self._working_set: np.ndarray | None = None

    def reset(self) -> None:  # noqa: D102
        self._working_set = None

    def build(self, problem: AllocationProblem) -> QPData:  # noqa: D102
        return build_qp(
            problem, priority_row_factors(problem, self.gamma), self.effort, description="wls"
        )

    def convex(self, problem, lo_x, hi_x) -> ConvexSolution | None:  # noqa: D102
        factors = priority_row_factors(problem, self.gamma)
        qp = self.bounded_qp(lambda: build_qp(problem, factors, self.effort), lo_x, hi_x)
        start = perf_counter()
        y, working, iterations = solve_box_qp(
            qp.H, qp.h, qp.lo, qp.hi, self._working_set if self.warm_start else None
        )
        self._solve_time += perf_counter() - start
        self._solves += 1
        if y is None:
            self._working_set = None
            raise SolveFailed(f"active set did not converge in {iterations} iterations")
        self._working_set = working
        x = qp.x_from_y(snap(y, qp.lo, qp.hi))
        if not self.need_key:
            return ConvexSolution(x, ())
        return ConvexSolution(x, (objective_value(problem, x, factors, self.effort),))
