"""``hqp``: strict (lexicographic) priorities, each level minimised in turn.

Level 1's weighted residual is minimised within the bounds; level 2's is minimised among the
forces that keep level 1 at what it achieved (within a band of ``band`` in normalised row units,
``1e-8`` by default); and so on; finally the effort is minimised among the forces that keep every
level. A level that cannot be attained within the limits is reported in ``infeasible_tasks``
(status ``"task_infeasible"``): the lower levels still get what is left. When every level is
attainable this is one QP (see :mod:`varact.allocation.staged`).

Residual stages carry a regularisation ``reg * h_ref`` (``1e-8`` relative; at least the
backend's ``min_regularisation``, ``1e-5`` for first-order and interior-point solvers) so that
their solution is unique; it moves a level's achieved value by a relative O(reg) only when that
level is not attainable.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from varact.allocation.base import Allocator
from varact.allocation.constrained import (
    BackendAllocator,
    ConstrainedAllocator,
    ConvexSolution,
    SolveFailed,
    band_option,
    reg_option,
)
from varact.allocation.formulation import QPData, build_qp, objective_value
from varact.allocation.hot_path import allocate_banded
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult
from varact.allocation.staged import solve_staged

__all__ = ["HierarchicalQP"]


class HierarchicalQP(BackendAllocator):
    """Strict-priority allocator (``hqp``).

    Parameters
    ----------
    solver
        Backend name (default ``"daqp"``).
    effort
        Relative effort weight of the final stage, > 0.
    dead_zones, max_nodes
        See :class:`~varact.allocation.constrained.ConstrainedAllocator`.
    band
        Equality band, normalised row units.
    reg
        Relative regularisation of the residual stages.
    solver_options
        Settings passed to the backend.
    """

    name = "hqp"
    #: whether allocate may take the hot path (set in __init__; False for old pickles)
    _hot = False

    def __init__(
        self,
        *,
        solver: str = "daqp",
        effort: float = 1e-3,
        dead_zones: str = "exact",
        max_nodes: int = 256,
        band: float = 1e-8,
        reg: float = 1e-8,
        solver_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(solver, solver_options, effort=effort, dead_zones=dead_zones,
                         max_nodes=max_nodes)
        self.band = band_option(band)
        self.reg = reg_option(reg)
        cls = type(self)
        #: this class, or a subclass that changes none of what the hot path replaces
        self._hot = (cls.solve is ConstrainedAllocator.solve
                     and cls.convex is HierarchicalQP.convex
                     and cls.run_backend is ConstrainedAllocator.run_backend)

    def allocate(self, problem: AllocationProblem) -> AllocationResult:
        """Solve ``problem`` (see :meth:`Allocator.allocate`).

        When every level is attainable one QP decides (every level a band around its target):
        by the hot path (:mod:`varact.allocation.hot_path`) when the problem allows it.
        """
        if self._hot and self._hot_path_applies(problem):
            return self._allocate_hot(problem, allocate_banded)
        return Allocator.allocate(self, problem)

    def build(self, problem: AllocationProblem) -> QPData:
        """Return the optimistic QP: every level as an equality band, minimise the effort."""
        rows = np.flatnonzero(problem.held)
        return build_qp(
            problem,
            np.zeros(problem.n_rows),
            self.effort,
            hard_rows=rows,
            band=self.band,
            description="hqp: every level as an equality band",
        )

    def convex(self, problem, lo_x, hi_x) -> ConvexSolution | None:  # noqa: D102
        zero = np.zeros(problem.n_rows)
        timer = [0.0]
        outcome = solve_staged(
            problem,
            self._stage_run(),
            len(problem.levels),
            zero,
            self.effort,
            lo_x,
            hi_x,
            band=self.band,
            reg=max(self.reg, self.backend.min_regularisation),
            timer=timer,
        )
        self._build_time += timer[0]
        if outcome.failed:
            raise SolveFailed(f"{self.solver_name} returned no solution")
        x = outcome.x
        names = tuple(
            t.name
            for t in problem.tasks
            if problem.levels.index(t.priority) in outcome.infeasible_levels
        )
        if not self.need_key:
            return ConvexSolution(x, (), names)
        r = problem.Gs @ x - problem.ts
        weighted = problem.row_weights * r * r
        # an attained level counts 0: its residual is band round-off, which must not decide
        # between dead-zone nodes (an unattained level's residual does)
        key = tuple(
            float(weighted[rows].sum()) if j in outcome.infeasible_levels else 0.0
            for j, rows in enumerate(problem.level_rows)
        )
        key += (objective_value(problem, x, zero, self.effort),)
        return ConvexSolution(x, key, names)
